// clearroute-drive's GL path (--renderer gl): a drive's views drawn by the OpenGL ES 3.0 renderer
// (gl_renderer.h), the occlusion-free deformation applied by the reference vertex shader
// (deform_shader.h) instead of deformPositions on the host, and the route measured on the GL depth
// buffer by the CPU path's metric (visibility.h). Design and measurements: docs/design/gpu.md.
//
// The scene of a view is the CPU path's, handed over undeformed: the drawn tiles' original meshes
// (cached on the GPU under their tile address), driveLines (drive_scene.h) with the tiles' roads
// through the field in the shader and its last two lines, the route behind and ahead of the car,
// drawn where the caller placed them (the drive moves them with OcclusionFreeView::deformDraped,
// which follows the drawn triangles exactly), and the car at its original position.
//
// Frames and units as render.h: world = the tileset ENU frame (metres, z up); screen pixels x
// right, y down. Thread-safety: one DriveGl per thread at a time (it owns a GL context). Errors:
// nothing throws; no EGL display or context, a build without GL (CLEARROUTE_BUILD_GL=OFF) and GL
// errors come back as errors.
#pragma once

#include <clearroute/camera.h>
#include <clearroute/deform.h>
#include <clearroute/gl_renderer.h>
#include <clearroute/render.h>
#include <clearroute/result.h>
#include <clearroute/tile.h>

#include <memory>
#include <span>
#include <string>
#include <vector>

namespace clearroute::tools {

/// The GL renderer's scene of one drive view: `meshes` as given (their keys name their tiles),
/// `lines` as driveLines makes them (all but the last two go through the field; the last two, the
/// route behind and ahead of the car, are placed), the car at its original position.
GlScene driveGlScene(std::span<const GlMesh> meshes, std::span<const RenderLine> lines, const Enu& car,
                     double headingRad);

/// One layer's meshes and their GL cache keys (glMeshKey: a tile's surface or skirt).
struct DriveGlMeshes {
  std::vector<RenderMesh> meshes;
  std::vector<std::uint64_t> keys;  ///< keys[k] is meshes[k]'s
};

/// The GL renderer as clearroute-drive uses it.
class DriveGl {
 public:
  /// Opens the GL renderer (a hardware EGL device first, else Mesa's llvmpipe). Errors: no EGL
  /// display or ES 3.0 context on any platform (each one's reason), or a build without GL.
  static Result<std::unique_ptr<DriveGl>> open();
  ~DriveGl();
  DriveGl(const DriveGl&) = delete;
  DriveGl& operator=(const DriveGl&) = delete;

  /// What the renderer runs on, in one line: "llvmpipe (LLVM 15.0.6, 256 bits); OpenGL ES 3.2 Mesa
  /// 22.3.6; EGL surfaceless; software".
  [[nodiscard]] std::string deviceLine() const;

  /// Draws one view: `near` (original positions, their textures) with `camera`, after `distant`
  /// with `distantCamera` when it is not null (GlScene's distant layer), `lines`
  /// as driveLines makes them (see driveGlScene), `field` null for the perspective view. Fills
  /// `out` with the colour and the terrain's depth (render.h's convention), so
  /// measureRouteVisibility reads it as it reads the CPU's. Errors: GL errors, a viewport the GL
  /// cannot hold, packDeformation's (gl_renderer.h); `out` is then cleared.
  ErrorList draw(const CameraView& camera, const DriveGlMeshes& near, const DriveGlMeshes& distant,
                 const CameraView* distantCamera, std::span<const RenderLine> lines, const Enu& car, double headingRad,
                 const ShadingOptions& shading, const ViewDeformation* field, FrameBuffers& out);

 private:
  struct State;
  explicit DriveGl(std::unique_ptr<State> state);
  std::unique_ptr<State> state_;
};

}  // namespace clearroute::tools
