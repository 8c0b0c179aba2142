#include "renderer/gl/context.h"

// epoxy's headers first: they must come before any system EGL/GL header.
#include <epoxy/egl.h>
#include <epoxy/gl.h>

#include <cstring>
#include <stdexcept>
#include <string>
#include <vector>

#include "renderer/log.h"

namespace arealight::gl {

struct Context::Egl {
  EGLDisplay display = EGL_NO_DISPLAY;
  EGLContext context = EGL_NO_CONTEXT;
};

namespace {

constexpr const char* kInstallHint =
    "install an EGL implementation: on Debian `apt-get install libegl1 libegl-mesa0 "
    "libgl1-mesa-dri` (Mesa, llvmpipe), or the NVIDIA driver for a GPU";

std::string egl_error_name(EGLint e) {
  switch (e) {
    case EGL_SUCCESS: return "EGL_SUCCESS";
    case EGL_NOT_INITIALIZED: return "EGL_NOT_INITIALIZED";
    case EGL_BAD_ACCESS: return "EGL_BAD_ACCESS";
    case EGL_BAD_ALLOC: return "EGL_BAD_ALLOC";
    case EGL_BAD_ATTRIBUTE: return "EGL_BAD_ATTRIBUTE";
    case EGL_BAD_CONFIG: return "EGL_BAD_CONFIG";
    case EGL_BAD_CONTEXT: return "EGL_BAD_CONTEXT";
    case EGL_BAD_DISPLAY: return "EGL_BAD_DISPLAY";
    case EGL_BAD_MATCH: return "EGL_BAD_MATCH";
    case EGL_BAD_PARAMETER: return "EGL_BAD_PARAMETER";
    default: return "EGL error " + std::to_string(e);
  }
}

[[noreturn]] void fail(const std::string& step) {
  throw std::runtime_error("EGL: " + step + " failed (" + egl_error_name(eglGetError()) + "); " +
                           kInstallHint);
}

bool has_client_extension(const char* name) {
  const char* ext = eglQueryString(EGL_NO_DISPLAY, EGL_EXTENSIONS);
  if (ext == nullptr) return false;
  const std::size_t n = std::strlen(name);
  for (const char* p = std::strstr(ext, name); p != nullptr; p = std::strstr(p + 1, name)) {
    if ((p == ext || p[-1] == ' ') && (p[n] == ' ' || p[n] == '\0')) return true;
  }
  return false;
}

struct DeviceChoice {
  EGLDeviceEXT device = nullptr;
  std::string description;
  int index = -1;
};

// The device platform: a hardware device preferred, or the one the caller names.
DeviceChoice choose_device(int gpu_index) {
  DeviceChoice choice;
  if (!has_client_extension("EGL_EXT_device_enumeration") ||
      !has_client_extension("EGL_EXT_platform_device")) {
    return choice;
  }
  EGLint count = 0;
  if (!eglQueryDevicesEXT(0, nullptr, &count) || count <= 0) return choice;
  std::vector<EGLDeviceEXT> devices(static_cast<std::size_t>(count));
  eglQueryDevicesEXT(count, devices.data(), &count);
  auto describe = [](EGLDeviceEXT d) {
    const char* ext = eglQueryDeviceStringEXT(d, EGL_EXTENSIONS);
    return std::string(ext != nullptr ? ext : "");
  };
  if (gpu_index >= 0) {
    if (gpu_index >= count) {
      throw std::runtime_error("EGL: --gpu " + std::to_string(gpu_index) + " asked for, but " +
                               std::to_string(count) + " EGL device(s) found");
    }
    choice.device = devices[std::size_t(gpu_index)];
    choice.description = describe(choice.device);
    choice.index = gpu_index;
    return choice;
  }
  for (int i = 0; i < count; ++i) {
    const std::string d = describe(devices[std::size_t(i)]);
    if (d.find("EGL_MESA_device_software") == std::string::npos) {
      choice = {devices[std::size_t(i)], d, i};
      return choice;
    }
  }
  choice = {devices[0], describe(devices[0]), 0};
  return choice;
}

void GLAPIENTRY debug_callback(GLenum /*source*/, GLenum type, GLuint /*id*/, GLenum severity,
                               GLsizei length, const GLchar* message, const void* /*user*/) {
  if (severity == GL_DEBUG_SEVERITY_NOTIFICATION) return;
  const LogLevel level = (type == GL_DEBUG_TYPE_ERROR) ? LogLevel::error : LogLevel::warn;
  log(level, "GL: " + std::string(message, length >= 0 ? std::size_t(length) : std::strlen(message)));
}

const char* gl_string(GLenum name) {
  const GLubyte* s = glGetString(name);
  return s != nullptr ? reinterpret_cast<const char*>(s) : "";
}

}  // namespace

std::unique_ptr<Context> Context::create(const ContextOptions& options) {
  std::unique_ptr<Context> ctx(new Context());
  ctx->egl_ = std::make_unique<Egl>();
  Egl& egl = *ctx->egl_;

  const DeviceChoice dev = choose_device(options.gpu_index);
  if (dev.device != nullptr) {
    egl.display = eglGetPlatformDisplayEXT(EGL_PLATFORM_DEVICE_EXT, dev.device, nullptr);
    EGLint major = 0, minor = 0;
    if (egl.display != EGL_NO_DISPLAY && eglInitialize(egl.display, &major, &minor)) {
      ctx->info_.platform = "device";
      ctx->info_.device = "EGL device " + std::to_string(dev.index) + " (" + dev.description + ")";
    } else {
      log_warn("EGL: device platform display could not be initialised; trying surfaceless");
      egl.display = EGL_NO_DISPLAY;
    }
  }
  if (egl.display == EGL_NO_DISPLAY) {
    if (options.gpu_index >= 0) fail("initialising the EGL device named by --gpu");
    if (!has_client_extension("EGL_MESA_platform_surfaceless")) {
      throw std::runtime_error(
          "EGL: neither the device platform nor EGL_MESA_platform_surfaceless is available; " +
          std::string(kInstallHint));
    }
    egl.display = eglGetPlatformDisplayEXT(EGL_PLATFORM_SURFACELESS_MESA, EGL_DEFAULT_DISPLAY, nullptr);
    if (egl.display == EGL_NO_DISPLAY) fail("eglGetPlatformDisplay(surfaceless)");
    EGLint major = 0, minor = 0;
    if (!eglInitialize(egl.display, &major, &minor)) fail("eglInitialize(surfaceless)");
    ctx->info_.platform = "surfaceless";
    ctx->info_.device = "Mesa surfaceless";
  }

  if (!eglBindAPI(EGL_OPENGL_API)) fail("eglBindAPI(EGL_OPENGL_API)");
  const EGLint config_attribs[] = {EGL_RENDERABLE_TYPE, EGL_OPENGL_BIT, EGL_NONE};
  EGLConfig config = nullptr;
  EGLint n = 0;
  EGLConfig chosen = nullptr;
  if (eglChooseConfig(egl.display, config_attribs, &config, 1, &n) && n > 0) chosen = config;
  const EGLint context_attribs[] = {EGL_CONTEXT_MAJOR_VERSION, 4,
                                    EGL_CONTEXT_MINOR_VERSION, 5,
                                    EGL_CONTEXT_OPENGL_PROFILE_MASK,
                                    EGL_CONTEXT_OPENGL_CORE_PROFILE_BIT,
                                    EGL_CONTEXT_OPENGL_DEBUG, options.debug ? EGL_TRUE : EGL_FALSE,
                                    EGL_NONE};
  egl.context = eglCreateContext(egl.display, chosen != nullptr ? chosen : EGL_NO_CONFIG_KHR,
                                 EGL_NO_CONTEXT, context_attribs);
  if (egl.context == EGL_NO_CONTEXT) fail("eglCreateContext (OpenGL 4.5 core)");
  if (!eglMakeCurrent(egl.display, EGL_NO_SURFACE, EGL_NO_SURFACE, egl.context)) {
    fail("eglMakeCurrent without a surface");
  }
  if (epoxy_gl_version() < 45) {
    throw std::runtime_error("GL: OpenGL 4.5 core needed, the context gives " +
                             std::string(gl_string(GL_VERSION)));
  }

  ctx->info_.vendor = gl_string(GL_VENDOR);
  ctx->info_.renderer = gl_string(GL_RENDERER);
  ctx->info_.version = gl_string(GL_VERSION);
  const std::string r = ctx->info_.renderer;
  ctx->info_.software = r.find("llvmpipe") != std::string::npos ||
                        r.find("softpipe") != std::string::npos ||
                        r.find("SwiftShader") != std::string::npos ||
                        ctx->info_.device.find("EGL_MESA_device_software") != std::string::npos;
  if (options.debug) {
    glEnable(GL_DEBUG_OUTPUT);
    glEnable(GL_DEBUG_OUTPUT_SYNCHRONOUS);
    glDebugMessageCallback(debug_callback, nullptr);
  }
  log_info("GL context: " + ctx->info_.platform + ", " + ctx->info_.vendor + ", " +
           ctx->info_.renderer + ", " + ctx->info_.version);
  return ctx;
}

Context::~Context() {
  if (egl_ && egl_->display != EGL_NO_DISPLAY) {
    eglMakeCurrent(egl_->display, EGL_NO_SURFACE, EGL_NO_SURFACE, EGL_NO_CONTEXT);
    if (egl_->context != EGL_NO_CONTEXT) eglDestroyContext(egl_->display, egl_->context);
    eglTerminate(egl_->display);
  }
}

void Context::make_current() {
  if (!eglMakeCurrent(egl_->display, EGL_NO_SURFACE, EGL_NO_SURFACE, egl_->context)) {
    fail("eglMakeCurrent");
  }
}

}  // namespace arealight::gl
