#include "hal/mujoco/offscreen.hpp"

#include <EGL/egl.h>
#include <EGL/eglext.h>
#include <GL/gl.h>

#include <cstring>

namespace drift::hal {

namespace {

std::string eglErrorText(const char* what) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "0x%04x", static_cast<unsigned>(eglGetError()));
  return std::string("EGL: ") + what + " failed (error " + buf +
         "; packages libegl1-mesa and libgl1-mesa-dri provide Mesa's surfaceless platform)";
}

}  // namespace

Result<std::unique_ptr<EglContext>> EglContext::create() {
  // The default display needs X or Wayland; Mesa's surfaceless platform needs neither.
  auto get_display = reinterpret_cast<PFNEGLGETPLATFORMDISPLAYEXTPROC>(
      eglGetProcAddress("eglGetPlatformDisplayEXT"));
  if (get_display == nullptr) {
    return makeError("EGL: eglGetPlatformDisplayEXT is missing (EGL_EXT_platform_base)");
  }
  EGLDisplay dpy = get_display(EGL_PLATFORM_SURFACELESS_MESA, EGL_DEFAULT_DISPLAY, nullptr);
  if (dpy == EGL_NO_DISPLAY) return makeError(eglErrorText("surfaceless display"));
  EGLint major = 0;
  EGLint minor = 0;
  if (eglInitialize(dpy, &major, &minor) == EGL_FALSE) {
    return makeError(eglErrorText("eglInitialize"));
  }
  const EGLint attrs[] = {EGL_SURFACE_TYPE,
                          EGL_PBUFFER_BIT,
                          EGL_RENDERABLE_TYPE,
                          EGL_OPENGL_BIT,
                          EGL_RED_SIZE,
                          8,
                          EGL_GREEN_SIZE,
                          8,
                          EGL_BLUE_SIZE,
                          8,
                          EGL_ALPHA_SIZE,
                          8,
                          EGL_DEPTH_SIZE,
                          24,
                          EGL_NONE};
  EGLConfig config{};
  EGLint count = 0;
  if (eglChooseConfig(dpy, attrs, &config, 1, &count) == EGL_FALSE || count < 1) {
    eglTerminate(dpy);
    return makeError(eglErrorText("eglChooseConfig (RGBA8, depth 24, OpenGL)"));
  }
  if (eglBindAPI(EGL_OPENGL_API) == EGL_FALSE) {
    eglTerminate(dpy);
    return makeError(eglErrorText("eglBindAPI(EGL_OPENGL_API)"));
  }
  EGLContext ctx = eglCreateContext(dpy, config, EGL_NO_CONTEXT, nullptr);
  if (ctx == EGL_NO_CONTEXT) {
    eglTerminate(dpy);
    return makeError(eglErrorText("eglCreateContext"));
  }
  if (eglMakeCurrent(dpy, EGL_NO_SURFACE, EGL_NO_SURFACE, ctx) == EGL_FALSE) {
    eglDestroyContext(dpy, ctx);
    eglTerminate(dpy);
    return makeError(eglErrorText("eglMakeCurrent without a surface"));
  }
  std::unique_ptr<EglContext> c(new EglContext());
  c->display_ = dpy;
  c->context_ = ctx;
  return c;
}

EglContext::~EglContext() {
  if (display_ == nullptr) return;
  eglMakeCurrent(display_, EGL_NO_SURFACE, EGL_NO_SURFACE, EGL_NO_CONTEXT);
  eglDestroyContext(display_, context_);
  eglTerminate(display_);
}

std::string EglContext::renderer() const {
  const auto* s = reinterpret_cast<const char*>(glGetString(GL_RENDERER));
  return s != nullptr ? s : "?";
}

Result<std::unique_ptr<FrameRenderer>> FrameRenderer::create(const mjModel* m, uint32_t width,
                                                             uint32_t height) {
  std::unique_ptr<FrameRenderer> r(new FrameRenderer());
  r->model_.reset(mj_copyModel(nullptr, m));
  if (!r->model_) return makeError("MuJoCo: mj_copyModel failed");
  if (static_cast<int>(width) > m->vis.global.offwidth ||
      static_cast<int>(height) > m->vis.global.offheight) {
    return makeError("hal.mujoco.cameras: " + std::to_string(width) + "x" + std::to_string(height) +
                     " exceeds the model's offscreen buffer " +
                     std::to_string(m->vis.global.offwidth) + "x" +
                     std::to_string(m->vis.global.offheight) +
                     " (<visual><global offwidth/offheight> in the MJCF)");
  }
  auto d = makeMjData(r->model_.get());
  if (!d) return makeError(d.error());
  r->data_ = std::move(d.value());
  r->width_ = width;
  r->height_ = height;
  mjv_defaultScene(&r->scene_);
  mjv_defaultOption(&r->option_);
  mjv_defaultCamera(&r->camera_);
  mjr_defaultContext(&r->context_);
  mjv_makeScene(r->model_.get(), &r->scene_, 2000);
  r->scene_made_ = true;
  mjr_makeContext(r->model_.get(), &r->context_, mjFONTSCALE_100);
  r->context_made_ = true;
  mjr_setBuffer(mjFB_OFFSCREEN, &r->context_);
  if (r->context_.currentBuffer != mjFB_OFFSCREEN) {
    return makeError("MuJoCo: the offscreen framebuffer is not available in this GL context");
  }
  r->flip_ = std::make_unique<uint8_t[]>(static_cast<size_t>(width) * height * 3);
  return r;
}

FrameRenderer::~FrameRenderer() {
  if (context_made_) mjr_freeContext(&context_);
  if (scene_made_) mjv_freeScene(&scene_);
}

Result<int> FrameRenderer::cameraId(const std::string& name) const {
  const int id = mj_name2id(model_.get(), mjOBJ_CAMERA, name.c_str());
  if (id < 0) return makeError("hal.mujoco.cameras: the scene has no camera '" + name + "'");
  return id;
}

void FrameRenderer::render(int cam, const double* qpos, std::span<uint8_t> rgb) {
  const mjModel* m = model_.get();
  mjData* d = data_.get();
  std::memcpy(d->qpos, qpos, sizeof(double) * static_cast<size_t>(m->nq));
  mj_kinematics(m, d);
  mj_comPos(m, d);
  mj_camlight(m, d);
  camera_.type = mjCAMERA_FIXED;
  camera_.fixedcamid = cam;
  mjv_updateScene(m, d, &option_, nullptr, &camera_, mjCAT_ALL, &scene_);
  const mjrRect vp{0, 0, static_cast<int>(width_), static_cast<int>(height_)};
  mjr_render(vp, &scene_, &context_);
  mjr_readPixels(flip_.get(), nullptr, vp, &context_);
  const size_t row = static_cast<size_t>(width_) * 3;
  for (uint32_t y = 0; y < height_ && rgb.size() >= row * height_; ++y) {
    std::memcpy(rgb.data() + row * y, flip_.get() + row * (height_ - 1 - y), row);
  }
}

}  // namespace drift::hal
