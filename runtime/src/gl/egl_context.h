// A headless EGL display and OpenGL ES 3.0 context (private to the GL renderer, gl_renderer.h).
#pragma once

#include <clearroute/gl_renderer.h>
#include <clearroute/result.h>

#include <EGL/egl.h>

#include <memory>

namespace clearroute::detail {

/// One EGL context on a display of its own choosing. Not copyable; destroying it destroys the
/// context, and terminates the display when no other EglContext of this process uses it.
class EglContext {
 public:
  /// Tries, in order: hardware EGL devices (when preferHardware), Mesa's surfaceless platform,
  /// software EGL devices, the default display. Errors name each platform tried and why it failed.
  static Result<std::unique_ptr<EglContext>> open(bool preferHardware);
  ~EglContext();
  EglContext(const EglContext&) = delete;
  EglContext& operator=(const EglContext&) = delete;

  /// Makes the context current on the calling thread; false (with the EGL error) on failure.
  bool makeCurrent(std::string& error) const;
  /// The platform it was opened on and the GL strings.
  [[nodiscard]] const GlDeviceInfo& info() const { return info_; }

 private:
  EglContext() = default;
  EGLDisplay display_ = EGL_NO_DISPLAY;
  EGLContext context_ = EGL_NO_CONTEXT;
  EGLSurface surface_ = EGL_NO_SURFACE;  // a 1 x 1 pbuffer where surfaceless contexts are not supported
  GlDeviceInfo info_;
};

}  // namespace clearroute::detail
