// Headless EGL (egl_context.h): device enumeration, Mesa surfaceless, the default display.
#include "egl_context.h"

#include <EGL/eglext.h>
#include <GLES3/gl3.h>

#include <cstring>
#include <map>
#include <mutex>
#include <string>
#include <vector>

namespace clearroute::detail {
namespace {

// EGL displays are per process: initialising one twice is harmless, terminating it ends every
// context on it. Count the contexts per display and terminate with the last.
std::mutex g_displaysMutex;
std::map<EGLDisplay, int> g_displayUsers;

std::string eglErrorName(EGLint e) {
  switch (e) {
    case EGL_SUCCESS:
      return "EGL_SUCCESS";
    case EGL_NOT_INITIALIZED:
      return "EGL_NOT_INITIALIZED";
    case EGL_BAD_ACCESS:
      return "EGL_BAD_ACCESS";
    case EGL_BAD_ALLOC:
      return "EGL_BAD_ALLOC";
    case EGL_BAD_ATTRIBUTE:
      return "EGL_BAD_ATTRIBUTE";
    case EGL_BAD_CONFIG:
      return "EGL_BAD_CONFIG";
    case EGL_BAD_CONTEXT:
      return "EGL_BAD_CONTEXT";
    case EGL_BAD_DISPLAY:
      return "EGL_BAD_DISPLAY";
    case EGL_BAD_MATCH:
      return "EGL_BAD_MATCH";
    case EGL_BAD_PARAMETER:
      return "EGL_BAD_PARAMETER";
    case EGL_BAD_SURFACE:
      return "EGL_BAD_SURFACE";
    default:
      return "EGL error " + std::to_string(e);
  }
}

bool hasExtension(const char* list, const char* name) {
  if (list == nullptr) return false;
  const std::size_t n = std::strlen(name);
  for (const char* p = list; (p = std::strstr(p, name)) != nullptr; p += n)
    if ((p == list || p[-1] == ' ') && (p[n] == ' ' || p[n] == '\0')) return true;
  return false;
}

// A display to try: how it is obtained and what to call it in messages.
struct Candidate {
  std::string platform;
  EGLenum eglPlatform = 0;  // 0: eglGetDisplay(EGL_DEFAULT_DISPLAY)
  void* nativeDisplay = nullptr;
};

void releaseDisplay(EGLDisplay display) {
  std::lock_guard lock(g_displaysMutex);
  auto it = g_displayUsers.find(display);
  if (it == g_displayUsers.end() || --it->second > 0) return;
  g_displayUsers.erase(it);
  eglTerminate(display);
}

}  // namespace

Result<std::unique_ptr<EglContext>> EglContext::open(bool preferHardware) {
  const char* clientExtensions = eglQueryString(EGL_NO_DISPLAY, EGL_EXTENSIONS);
  auto getPlatformDisplay =
      reinterpret_cast<PFNEGLGETPLATFORMDISPLAYEXTPROC>(eglGetProcAddress("eglGetPlatformDisplayEXT"));
  std::vector<Candidate> hardware, software;
  if (getPlatformDisplay != nullptr && hasExtension(clientExtensions, "EGL_EXT_device_enumeration") &&
      hasExtension(clientExtensions, "EGL_EXT_platform_device")) {
    auto queryDevices = reinterpret_cast<PFNEGLQUERYDEVICESEXTPROC>(eglGetProcAddress("eglQueryDevicesEXT"));
    auto queryDeviceString =
        reinterpret_cast<PFNEGLQUERYDEVICESTRINGEXTPROC>(eglGetProcAddress("eglQueryDeviceStringEXT"));
    EGLDeviceEXT devices[16];
    EGLint count = 0;
    if (queryDevices != nullptr && queryDeviceString != nullptr && queryDevices(16, devices, &count))
      for (EGLint i = 0; i < count; ++i) {
        const bool isSoftware = hasExtension(queryDeviceString(devices[i], EGL_EXTENSIONS), "EGL_MESA_device_software");
        (isSoftware ? software : hardware)
            .push_back({"device " + std::to_string(i), EGL_PLATFORM_DEVICE_EXT, devices[i]});
      }
  }
  std::vector<Candidate> order;
  if (preferHardware) order.insert(order.end(), hardware.begin(), hardware.end());
  if (getPlatformDisplay != nullptr && hasExtension(clientExtensions, "EGL_MESA_platform_surfaceless"))
    order.push_back({"surfaceless", EGL_PLATFORM_SURFACELESS_MESA, nullptr});
  order.insert(order.end(), software.begin(), software.end());
  if (!preferHardware) order.insert(order.end(), hardware.begin(), hardware.end());
  order.push_back({"default", 0, nullptr});

  std::vector<std::string> failures;
  for (const Candidate& c : order) {
    auto fail = [&](const std::string& what) { failures.push_back(c.platform + ": " + what); };
    const EGLDisplay display = c.eglPlatform != 0 ? getPlatformDisplay(c.eglPlatform, c.nativeDisplay, nullptr)
                                                  : eglGetDisplay(EGL_DEFAULT_DISPLAY);
    if (display == EGL_NO_DISPLAY) {
      fail("no display (" + eglErrorName(eglGetError()) + ")");
      continue;
    }
    EGLint major = 0, minor = 0;
    {
      std::lock_guard lock(g_displaysMutex);
      if (!eglInitialize(display, &major, &minor)) {
        fail("eglInitialize failed (" + eglErrorName(eglGetError()) + ")");
        continue;
      }
      ++g_displayUsers[display];
    }
    std::unique_ptr<EglContext> ctx(new EglContext());
    ctx->display_ = display;
    const bool surfaceless = hasExtension(eglQueryString(display, EGL_EXTENSIONS), "EGL_KHR_surfaceless_context");
    const EGLint configAttributes[] = {EGL_RENDERABLE_TYPE, EGL_OPENGL_ES3_BIT, EGL_SURFACE_TYPE,
                                       surfaceless ? EGL_DONT_CARE : EGL_PBUFFER_BIT, EGL_NONE};
    EGLConfig config = nullptr;
    EGLint configs = 0;
    if (!eglBindAPI(EGL_OPENGL_ES_API) || !eglChooseConfig(display, configAttributes, &config, 1, &configs) ||
        configs < 1) {
      fail("no OpenGL ES 3 config (" + eglErrorName(eglGetError()) + ")");
      continue;  // ctx's destructor releases the display
    }
    const EGLint contextAttributes[] = {EGL_CONTEXT_MAJOR_VERSION, 3, EGL_CONTEXT_MINOR_VERSION, 0, EGL_NONE};
    ctx->context_ = eglCreateContext(display, config, EGL_NO_CONTEXT, contextAttributes);
    if (ctx->context_ == EGL_NO_CONTEXT) {
      fail("no OpenGL ES 3.0 context (" + eglErrorName(eglGetError()) + ")");
      continue;
    }
    if (!surfaceless) {
      const EGLint pbufferAttributes[] = {EGL_WIDTH, 1, EGL_HEIGHT, 1, EGL_NONE};
      ctx->surface_ = eglCreatePbufferSurface(display, config, pbufferAttributes);
      if (ctx->surface_ == EGL_NO_SURFACE) {
        fail("no pbuffer surface (" + eglErrorName(eglGetError()) + ")");
        continue;
      }
    }
    std::string error;
    if (!ctx->makeCurrent(error)) {
      fail(error);
      continue;
    }
    auto glString = [](GLenum name) {
      const auto* s = reinterpret_cast<const char*>(glGetString(name));
      return std::string(s != nullptr ? s : "");
    };
    ctx->info_.platform = c.eglPlatform == EGL_PLATFORM_DEVICE_EXT ? "device"
                          : c.eglPlatform == 0                     ? "default"
                                                                   : c.platform;
    ctx->info_.vendor = glString(GL_VENDOR);
    ctx->info_.renderer = glString(GL_RENDERER);
    ctx->info_.version = glString(GL_VERSION);
    const std::string& r = ctx->info_.renderer;
    ctx->info_.software = r.find("llvmpipe") != std::string::npos || r.find("softpipe") != std::string::npos ||
                          r.find("swrast") != std::string::npos;
    if (ctx->info_.version.rfind("OpenGL ES 3", 0) != 0) {
      fail("the context is " + ctx->info_.version + ", not OpenGL ES 3");
      continue;
    }
    return {std::move(ctx), {}};
  }
  std::string message = "no EGL display with an OpenGL ES 3.0 context";
  for (const std::string& f : failures) message += "; " + f;
  return Result<std::unique_ptr<EglContext>>::failure(message);
}

EglContext::~EglContext() {
  if (display_ == EGL_NO_DISPLAY) return;
  if (eglGetCurrentContext() == context_) eglMakeCurrent(display_, EGL_NO_SURFACE, EGL_NO_SURFACE, EGL_NO_CONTEXT);
  if (surface_ != EGL_NO_SURFACE) eglDestroySurface(display_, surface_);
  if (context_ != EGL_NO_CONTEXT) eglDestroyContext(display_, context_);
  releaseDisplay(display_);
}

bool EglContext::makeCurrent(std::string& error) const {
  if (eglGetCurrentContext() == context_ && eglGetCurrentDisplay() == display_) return true;
  if (eglMakeCurrent(display_, surface_, surface_, context_)) return true;
  error = "eglMakeCurrent failed (" + eglErrorName(eglGetError()) + ")";
  return false;
}

}  // namespace clearroute::detail
