// The only daemon source that includes a GL header: the context lives and dies on this thread.
#include "server/daemon/render_queue.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <stdexcept>

#include "renderer/cpu/cpu_pipeline.h"
#include "renderer/frame_bytes.h"
#include "renderer/gl/context.h"
#include "renderer/gl/gpu_scene.h"
#include "renderer/log.h"
#include "renderer/scene/pose.h"

namespace arealight::daemon {

using Clock = std::chrono::steady_clock;

static double ms_since(Clock::time_point t) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t).count();
}

RenderJob::State RenderJob::state() const {
  std::lock_guard lock(mu_);
  return state_;
}

bool RenderJob::wait_for(std::chrono::milliseconds timeout) {
  std::unique_lock lock(mu_);
  return cv_.wait_for(lock, timeout, [&] {
    return state_ == State::done || state_ == State::failed || state_ == State::cancelled;
  });
}

void RenderJob::finish(State s) {
  {
    std::lock_guard lock(mu_);
    state_ = s;
  }
  cv_.notify_all();
}

struct RenderQueue::Gpu {
  std::unique_ptr<gl::Context> context;
  std::unique_ptr<Pipeline> pipeline;
  struct Copy {
    std::weak_ptr<SceneEntry> entry;
    std::shared_ptr<GpuScene> gpu;
    std::uint64_t geometry_version = 0;
    ScenePoser poser;  // the scene at the frame's scene time, when something in it moves
  };
  std::map<std::uint64_t, Copy> copies;  // by SceneEntry::uid

  // GPU copies of scenes the store no longer holds are freed here, on the GL thread.
  void sweep() {
    for (auto it = copies.begin(); it != copies.end();) {
      auto e = it->second.entry.lock();
      if (!e || e->dropped) {
        it = copies.erase(it);
      } else {
        ++it;
      }
    }
  }
};

RenderQueue::RenderQueue(int capacity, int gpu_index)
    : gpu_(std::make_unique<Gpu>()), capacity_(capacity), gpu_index_(gpu_index) {}

RenderQueue::~RenderQueue() { stop(); }

void RenderQueue::start() {
  thread_ = std::thread([this] { run(); });
  std::unique_lock lock(mu_);
  ready_cv_.wait(lock, [&] { return ready_; });
}

void RenderQueue::stop() { stop(std::chrono::milliseconds::max()); }

bool RenderQueue::stop(std::chrono::milliseconds grace) {
  std::deque<std::shared_ptr<RenderJob>> dropped;
  {
    std::lock_guard lock(mu_);
    stopping_ = true;
    dropped.swap(jobs_);
  }
  for (auto& job : dropped) {
    job->error = "the daemon is shutting down";
    job->finish(RenderJob::State::cancelled);
  }
  cv_.notify_all();
  space_cv_.notify_all();
  if (!thread_.joinable()) return true;
  {
    std::unique_lock lock(mu_);
    const auto exited = [&] { return exited_; };
    if (grace == std::chrono::milliseconds::max()) {
      exited_cv_.wait(lock, exited);
    } else if (!exited_cv_.wait_for(lock, grace, exited)) {
      return false;
    }
  }
  thread_.join();
  return true;
}

bool RenderQueue::submit(const std::shared_ptr<RenderJob>& job) {
  {
    std::lock_guard lock(mu_);
    if (stopping_ || int(jobs_.size()) >= capacity_) return false;
    job->enqueued_ = Clock::now();
    jobs_.push_back(job);
  }
  cv_.notify_one();
  return true;
}

bool RenderQueue::submit_blocking(const std::shared_ptr<RenderJob>& job,
                                  const std::function<bool()>& keep_waiting) {
  std::unique_lock lock(mu_);
  for (;;) {
    if (stopping_) return false;
    if (int(jobs_.size()) < capacity_) break;
    space_cv_.wait_for(lock, std::chrono::milliseconds(50));
    if (!keep_waiting()) return false;
  }
  job->enqueued_ = Clock::now();
  jobs_.push_back(job);
  lock.unlock();
  cv_.notify_one();
  return true;
}

std::size_t RenderQueue::depth() const {
  std::lock_guard lock(mu_);
  return jobs_.size();
}

void RenderQueue::run() {
  try {
    gl::ContextOptions options;
    options.gpu_index = gpu_index_;
    options.debug = true;  // GL errors and warnings reach the log
    gpu_->context = gl::Context::create(options);
    gpu_->context->make_current();
    gpu_->pipeline = std::make_unique<Pipeline>(*gpu_->context);
    // Compile the default path's shaders now: the first request is not slowed by it, and a
    // shader the driver refuses shows in /v1/health instead of failing renders one by one.
    try {
      gpu_->pipeline->warm_up();
    } catch (const std::exception& e) {
      throw std::runtime_error(std::string("the renderer's warm-up frame failed: ") + e.what());
    }
    const gl::ContextInfo& info = gpu_->context->info();
    gl_ = {true,          "",           info.platform, info.device, info.vendor,
           info.renderer, info.version, info.software};
  } catch (const std::exception& e) {
    gl_.ok = false;
    gl_.error = e.what();
    log_error(std::string("arealightd: no GL context: ") + e.what());
  }
  {
    std::lock_guard lock(mu_);
    ready_ = true;
  }
  ready_cv_.notify_all();

  for (;;) {
    std::shared_ptr<RenderJob> job;
    {
      std::unique_lock lock(mu_);
      cv_.wait_for(lock, std::chrono::seconds(1), [&] { return stopping_ || !jobs_.empty(); });
      if (stopping_ && jobs_.empty()) break;
      if (!jobs_.empty()) {
        job = std::move(jobs_.front());
        jobs_.pop_front();
      }
    }
    if (job) {
      space_cv_.notify_one();
      job->queue_ms = ms_since(job->enqueued_);
      if (job->cancel) {
        job->error = "cancelled: the client went away";
        job->finish(RenderJob::State::cancelled);
      } else if (!gl_.ok) {
        job->error = "no GL context: " + gl_.error;
        job->finish(RenderJob::State::failed);
      } else {
        {
          std::lock_guard lock(job->mu_);
          job->state_ = RenderJob::State::running;
        }
        const auto t0 = Clock::now();
        RenderJob::State result = RenderJob::State::done;
        try {
          render(*job);
        } catch (const std::exception& e) {
          job->error = e.what();
          result = RenderJob::State::failed;
        }
        job->render_ms = ms_since(t0);
        job->scene.reset();  // the waiter may hold the last reference; GPU copies stay here
        job->finish(result);
      }
    }
    gpu_->sweep();
  }
  gpu_->copies.clear();
  gpu_->pipeline.reset();
  gpu_->context.reset();
  {
    std::lock_guard lock(mu_);
    exited_ = true;
  }
  exited_cv_.notify_all();
}

void RenderQueue::render(RenderJob& job) {
  SceneEntry& entry = *job.scene;
  // A video on a light texture shows the frame of the job's scene time: decoded here, one frame
  // per video that moved on, with no lock held; then swapped into the scene, briefly exclusive.
  for (const SceneEntry::DueFrame& due : entry.due_video_frames(job.time)) {
    Image image;
    std::string error;
    if (!due.decoder->frame(due.frame, image, error)) continue;  // a damaged frame: keep the last
    entry.show_video_frame(due, std::move(image));
  }
  // The frame draws from a snapshot of the scene, with no lock held: an edit meanwhile copies
  // the scene (copy-on-write) rather than waiting for the frame.
  SceneEntry::Snapshot snapshot = entry.snapshot();
  std::shared_ptr<const Scene>& scene = snapshot.scene;
  const std::uint64_t geometry_version = snapshot.geometry_version;
  struct Release {
    SceneEntry& entry;
    std::shared_ptr<const Scene>& scene;
    ~Release() { entry.release(scene); }
  } release{entry, scene};
  bool uploaded = false;
  Gpu::Copy& copy = gpu_->copies[entry.uid];
  // Animations at the job's scene time and placed nodes move primitives: the posed copy is the
  // render thread's own, the snapshot stays untouched.
  const Scene& drawn = copy.poser.pose(*scene, std::max(0.0, job.animation_time.value_or(job.time)));
  if (!copy.gpu || copy.geometry_version != geometry_version) {
    copy.gpu.reset();  // free the old copy before building the new one
    copy.entry = job.scene;
    copy.gpu = gpu_->pipeline->upload(drawn);
    copy.geometry_version = geometry_version;
    uploaded = true;
  }
  job.frame = gpu_->pipeline->render(*copy.gpu, drawn, job.camera, job.settings);
  // The frame's working memory stays with the backend that drew it (render_queue.h).
  if (job.frame.backend == Backend::cpu) {
    cpu_frame_held_ = cpu_workspace_held();
  } else {
    gl_frame_held_ = gl_frame_bytes(job.settings);
  }
  // The posed copy counts with the GPU copy in the scene's share of the budget; the CPU
  // backend's Embree copy (built by its first CPU frame, kept with the GPU copy) beside them.
  const std::size_t before = entry.gpu_bytes + entry.cpu_backend_bytes;
  entry.posed_bytes = copy.poser.bytes();
  entry.gpu_bytes = gpu_bytes(*copy.gpu) + copy.poser.bytes();
  const std::shared_ptr<RayScene>& rays = copy.gpu->ray_scene();
  entry.cpu_backend_bytes = rays ? cpu_scene_bytes(*rays, drawn) : 0;
  // Grown (an upload, a first CPU frame, a posed copy): the budget is checked again.
  if ((uploaded || entry.gpu_bytes + entry.cpu_backend_bytes > before) && on_upload)
    on_upload(entry);
}

}  // namespace arealight::daemon
