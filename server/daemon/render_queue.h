// The render thread: the one thread that owns the GL context and the Pipeline, fed by a bounded
// queue of jobs. HTTP threads submit jobs and wait; nothing here exposes a GL type.
#pragma once

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <deque>
#include <functional>
#include <memory>
#include <mutex>
#include <string>
#include <thread>

#include "renderer/pipeline.h"
#include "server/daemon/scene_store.h"

namespace arealight::daemon {

struct RenderJob {
  std::shared_ptr<SceneEntry> scene;
  Camera camera;
  RenderSettings settings;
  double time = 0.0;
  // Node animations' scene time when it is not `time` (a session holding animations still).
  std::optional<double> animation_time;

  enum class State { queued, running, done, failed, cancelled };
  // Set by the waiter when its client went away: a queued job is skipped.
  std::atomic<bool> cancel{false};

  // Results, valid once the job is done (state(), wait_for).
  Frame frame;
  std::string error;
  double queue_ms = 0.0;   // waiting in the queue
  double render_ms = 0.0;  // on the render thread, upload included

  State state() const;
  // Waits up to `timeout` for the job to finish; true when it has.
  bool wait_for(std::chrono::milliseconds timeout);

 private:
  friend class RenderQueue;
  void finish(State s);
  mutable std::mutex mu_;
  std::condition_variable cv_;
  State state_ = State::queued;
  std::chrono::steady_clock::time_point enqueued_;
};

struct GlInfo {
  bool ok = false;
  std::string error;  // why no context could be made
  std::string platform, device, vendor, renderer, version;
  bool software = false;
};

class RenderQueue {
 public:
  RenderQueue(int capacity, int gpu_index);
  ~RenderQueue();

  // Starts the render thread and waits until it has a context (or failed to make one).
  void start();
  // Cancels what waits, finishes what runs, joins the thread.
  void stop();
  // The same, waiting at most `grace` for a running frame: false when the thread is still in it
  // (not joined; the process must exit without destroying this queue).
  bool stop(std::chrono::milliseconds grace);

  // False when the queue is full (the caller answers 429) or stopped.
  bool submit(const std::shared_ptr<RenderJob>& job);
  // For streams: waits for room instead of failing, while `keep_waiting` says so.
  bool submit_blocking(const std::shared_ptr<RenderJob>& job,
                       const std::function<bool()>& keep_waiting);

  const GlInfo& gl() const { return gl_; }
  // The frames' working memory the render thread holds now (renderer/frame_bytes.h), by backend:
  // the CPU backend's planes stay at the largest frame it rendered since a much smaller frame let
  // them go (cpu_workspace_held, renderer/cpu/cpu_pipeline.h); the GL pipeline's targets follow the last GL frame (each pass reallocates its own
  // to the frame's size; one a frame skips keeps the size of the last frame that ran it, so this
  // is an estimate).
  struct FrameHeld {
    std::size_t cpu = 0, gl = 0;
  };
  FrameHeld frame_held() const { return {cpu_frame_held_.load(), gl_frame_held_.load()}; }
  std::size_t depth() const;
  int capacity() const { return capacity_; }
  // Called on the render thread after a scene's copies (GPU, posed, CPU backend) were built or
  // grew, to re-check the budget.
  std::function<void(SceneEntry&)> on_upload;

 private:
  void run();
  void render(RenderJob& job);
  struct Gpu;  // the context, the pipeline and the GPU scene copies
  std::unique_ptr<Gpu> gpu_;
  std::atomic<std::size_t> cpu_frame_held_{0}, gl_frame_held_{0};
  int capacity_;
  int gpu_index_;
  GlInfo gl_;
  mutable std::mutex mu_;
  std::condition_variable cv_;        // jobs arrived or stopping
  std::condition_variable space_cv_;  // a slot freed
  std::condition_variable ready_cv_;
  bool ready_ = false;
  bool stopping_ = false;
  bool exited_ = false;  // run() returned
  std::condition_variable exited_cv_;
  std::deque<std::shared_ptr<RenderJob>> jobs_;
  std::thread thread_;
};

}  // namespace arealight::daemon
