// A headless OpenGL 4.5 core context through EGL: the device platform first (a hardware device
// preferred, or the one `gpu_index` names), then Mesa's surfaceless platform.
#pragma once

#include <memory>
#include <string>

namespace arealight::gl {

struct ContextOptions {
  int gpu_index = -1;  // -1: the first hardware device, else the first device, else surfaceless
  bool debug = true;   // GL debug output to the log
};

struct ContextInfo {
  std::string platform;  // "device" or "surfaceless"
  std::string device;    // EGL device extensions / name where known
  std::string vendor;
  std::string renderer;
  std::string version;
  bool software = false;  // llvmpipe and friends: timer queries misreport fragment work
};

class Context {
 public:
  // Throws std::runtime_error naming the failed step and what to install.
  static std::unique_ptr<Context> create(const ContextOptions& options = {});
  ~Context();
  Context(const Context&) = delete;
  Context& operator=(const Context&) = delete;

  const ContextInfo& info() const { return info_; }
  // Makes the context current on the calling thread (the render thread calls it once).
  void make_current();

 private:
  Context() = default;
  struct Egl;
  std::unique_ptr<Egl> egl_;
  ContextInfo info_;
};

}  // namespace arealight::gl
