#pragma once
// Offscreen MuJoCo rendering without a display: an EGL context on Mesa's surfaceless platform
// (no X, no Wayland, no GPU needed: llvmpipe renders on the CPU) and a FrameRenderer that draws
// one camera of a model from a qpos into RGB bytes.
//
// Thread contract: an EglContext is current on the thread that created it (makeCurrent() moves
// it); a FrameRenderer is used only on the thread where its context is current.

#include <mujoco/mujoco.h>

#include <cstdint>
#include <memory>
#include <span>
#include <string>

#include "base/result.hpp"
#include "hal/mujoco/scene.hpp"

namespace drift::hal {

class EglContext {
 public:
  // Initialises the surfaceless display, creates a desktop-OpenGL context and makes it current on
  // the calling thread (no surface: MuJoCo renders into its own framebuffer object).
  static Result<std::unique_ptr<EglContext>> create();
  ~EglContext();
  EglContext(const EglContext&) = delete;
  EglContext& operator=(const EglContext&) = delete;
  std::string renderer() const;  // GL_RENDERER, e.g. "llvmpipe (LLVM 15.0.6, 256 bits)"

 private:
  EglContext() = default;
  void* display_ = nullptr;
  void* context_ = nullptr;
};

class FrameRenderer {
 public:
  // A private copy of `m` (the HAL changes actuator gains of its own model every tick), a scene
  // and an mjrContext with an offscreen buffer of at least width x height.
  static Result<std::unique_ptr<FrameRenderer>> create(const mjModel* m, uint32_t width,
                                                       uint32_t height);
  ~FrameRenderer();
  FrameRenderer(const FrameRenderer&) = delete;
  FrameRenderer& operator=(const FrameRenderer&) = delete;

  // The id of MJCF camera `name`, or an error naming it.
  Result<int> cameraId(const std::string& name) const;
  // Draws camera `cam` at the pose `qpos` (model nq values) into `rgb` (width*height*3 bytes,
  // top row first). Kinematics only: contacts and forces play no part in a picture.
  void render(int cam, const double* qpos, std::span<uint8_t> rgb);
  uint32_t width() const { return width_; }
  uint32_t height() const { return height_; }

 private:
  FrameRenderer() = default;
  MjModelPtr model_;
  MjDataPtr data_;
  mjvScene scene_{};
  mjvOption option_{};
  mjvCamera camera_{};
  mjrContext context_{};
  bool scene_made_ = false;
  bool context_made_ = false;
  uint32_t width_ = 0;
  uint32_t height_ = 0;
  std::unique_ptr<uint8_t[]> flip_;  // bottom-up rows from OpenGL
};

}  // namespace drift::hal
