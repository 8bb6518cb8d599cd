// clearroute runtime: the GL renderer. OpenGL ES 3.0 through EGL, headless, drawing what the CPU
// reference renderer draws (render.h) with the deformation applied on the GPU by the reference
// vertex shader (deform_shader.h): the terrain with its baked texture and Lambert shading, lines
// (other roads, the route, past positions) with the same widths and depth-bias test, and the car.
//
// Context: EGL without a window. A hardware EGL device first (EGL_EXT_device_enumeration, the
// real driver on a machine with a GPU), then Mesa's surfaceless platform
// (EGL_MESA_platform_surfaceless: llvmpipe on a machine without one), then the default display;
// a 1 x 1 pbuffer where surfaceless contexts are not supported. Frames are drawn into an
// offscreen framebuffer at the camera's viewport (RGBA8UI colour, the window depth's bits in an
// R32UI target, DEPTH_COMPONENT32F depth) and read back.
//
// What comes back, for one scene handed to either renderer:
//   colour  FrameBuffers::color, an RGB8 Image, rows top to bottom (as render.h's);
//   depth   FrameBuffers::depth, the terrain's depth in render.h's convention (NDC z mapped to
//           [0, 1], 1 = far / empty, row-major from the top): lines and the car never write it,
//           so measureRouteVisibility (visibility.h) reads it exactly as it reads the CPU's.
// Why the depth goes through a colour target: ES 3.0 cannot glReadPixels a depth buffer; the
// terrain's fragment shader writes gl_FragCoord.z's bits beside its colour (docs/design/gpu.md).
//
// Frames and units: world = the tileset ENU frame, metres, z up; screen pixels x right, y down,
// as projection.h and render.h. The deformation (ViewDeformation, deform.h) moves every terrain
// vertex, every point of GlScene::lines and the car as deformPoint does; normals and texture
// coordinates stay the original's.
//
// Tiles' vertex and index buffers and textures are uploaded once and kept while they are used (an
// LRU keyed by GlMesh::key, bounded by GlRendererOptions::meshBudgetBytes); the field texture is
// uploaded every frame. Runs of kClusterTriangles triangles and line segments wholly off screen
// are left out before the GPU sees them (with a field in [0, 1] a point is drawn on the screen
// between its p and q, so the test spans the geometry's drop to the car's plane too); this
// changes no pixel. Steady frames allocate nothing on the host.
//
// Thread-safety: one GlRenderer owns one GL context; use it from one thread at a time (any thread:
// each call makes its context current on the calling thread). Distinct renderers may be used
// concurrently. Errors: nothing throws. No EGL display, no ES 3.0 context, a missing feature, a
// shader that does not compile or a GL error come back as errors (result.h); bad mesh data (indices
// out of range, non-finite positions) is skipped, as the CPU renderer skips it.
#pragma once

#include <clearroute/gl_export.h>
#include <clearroute/projection.h>
#include <clearroute/deform.h>
#include <clearroute/render.h>
#include <clearroute/result.h>
#include <clearroute/tile.h>

#include <cstddef>
#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <vector>

namespace clearroute {

struct GlRendererOptions {
  /// GPU memory for the cached meshes (vertex and index buffers, textures), bytes. Meshes of the
  /// frame being drawn stay even beyond it; the least recently drawn go first. 256 MiB: about 70
  /// Andorra tiles (3.7 MB each), several times a frame's three to six.
  std::size_t meshBudgetBytes = std::size_t{256} << 20;
  /// Take a hardware EGL device when there is one (false: Mesa's software rasteriser first).
  bool preferHardware = true;
};

/// The EGL display and GL implementation a renderer got.
struct GlDeviceInfo {
  std::string platform;                   ///< "device" (EGL device enumeration), "surfaceless" (Mesa) or "default"
  std::string vendor, renderer, version;  ///< GL_VENDOR, GL_RENDERER, GL_VERSION
  bool software = false;                  ///< a software rasteriser (llvmpipe, softpipe, swrast)
};

/// The cache key of a baked tile's mesh: its address (every level), its surface or its skirt
/// (TileMesh::skirt).
CLEARROUTE_GL_EXPORT std::uint64_t glMeshKey(TileAddress address, bool skirt = false);

/// A mesh to draw, with the key it is cached under: the same key must always name the same
/// mesh (a tile address does); a key whose vertex or index count, data or texture changed is
/// uploaded again. mesh.clusters is not used (the GPU clips).
struct GlMesh {
  std::uint64_t key = 0;
  RenderMesh mesh;  ///< original positions (ENU metres); the field is applied in the vertex shader
};

/// One frame's scene, in original (undeformed) world coordinates except `placedLines`.
struct GlScene {
  std::span<const GlMesh> meshes;
  /// Lines on the original terrain (roads): every point goes through the field as deformPoint.
  std::span<const RenderLine> lines;
  /// Lines already where they are drawn, drawn after `lines`: the field does not move them (a
  /// route the caller deformed with deformDraped, which follows the drawn triangles exactly).
  std::span<const RenderLine> placedLines;
  bool drawCar = true;
  Enu car;                   ///< the car's original position, ENU metres: the wedge's centroid goes through the field
  double carHeadingRad = 0;  ///< camera.h's heading convention
  /// The distant layer of a view to the horizon (render.h's DistantLayer): drawn first with
  /// `distantCamera` (the frame's camera with its own depth range) and no field, then the depth
  /// is cleared for `meshes`. Ignored without a camera or with another viewport.
  std::span<const GlMesh> distantMeshes{};
  const CameraView* distantCamera = nullptr;
};

/// What a draw call reads back. Without colour, FrameBuffers::color keeps its size but not its
/// pixels; without depth, FrameBuffers::depth is left empty (measureRouteVisibility then counts
/// no samples).
struct GlReadback {
  bool color = true;
  bool depth = true;
};

/// Where the host's time went in the last draw call, milliseconds of wall time on the calling
/// thread. The GPU's own time shows in readbackMs (a read-back waits for the frame) or in finish().
struct GlFrameTimings {
  double fieldMs = 0;     ///< packDeformation and the field texture's upload
  double uploadMs = 0;    ///< meshes uploaded because the cache did not hold them
  double drawMs = 0;      ///< culling and issuing the draw calls (terrain, lines, car)
  double readbackMs = 0;  ///< glReadPixels and the conversion to FrameBuffers
};

/// Counters of the mesh cache since the renderer was made.
struct GlCacheStats {
  std::size_t meshes = 0, bytes = 0;  ///< now cached
  std::size_t uploads = 0, hits = 0, evictions = 0;
};

class CLEARROUTE_GL_EXPORT GlRenderer {
 public:
  /// Opens an EGL display, makes an OpenGL ES 3.0 context and compiles the shaders. Errors: no
  /// EGL display or context on any platform (each one's reason), a shader that does not compile.
  static Result<std::unique_ptr<GlRenderer>> create(const GlRendererOptions& options = {});
  ~GlRenderer();
  GlRenderer(const GlRenderer&) = delete;
  GlRenderer& operator=(const GlRenderer&) = delete;

  [[nodiscard]] const GlDeviceInfo& device() const;
  [[nodiscard]] GlCacheStats cacheStats() const;
  [[nodiscard]] const GlFrameTimings& lastFrameTimings() const;

  /// Waits until the GPU has finished everything drawn so far (glFinish), for timing frames that
  /// read nothing back.
  void finish();

  /// Draws one frame: clears to shading.sky, draws the meshes z-buffered (GL_LESS: on ties the
  /// first drawn; back faces culled when shading.cullBackFaces), then the lines in order, then the
  /// car on top. `deformation`: null for the perspective view; otherwise its camera must be
  /// `camera` and its field is applied (packDeformation, deform_shader.h). Fills `out` as asked
  /// (GlReadback), at the camera's viewport; reuses its storage. Errors: the viewport outside
  /// 1 .. kMaxViewportPx or the GL's renderbuffer limit, packDeformation's errors, GL errors
  /// (`out` is then cleared).
  ErrorList draw(const CameraView& camera, const GlScene& scene, const ShadingOptions& shading,
                 const ViewDeformation* deformation, FrameBuffers& out, GlReadback readback = {});

  /// The terrain vertex shader's clip-space output (x, y, z, w per vertex) for the vertices xyz
  /// (ENU metres, 3 per vertex), read back with transform feedback: the positions the GPU draws,
  /// for tests and integrators checking the shader against deformPositions (deform.h). Screen
  /// pixels are x = (x / w + 1) / 2 * width, y = (1 - y / w) / 2 * height. Errors: as draw, and
  /// xyz not a multiple of 3.
  ErrorList clipPositions(const CameraView& camera, const ViewDeformation* deformation, std::span<const float> xyz,
                          std::vector<float>& clip);

  struct State;  ///< EGL and GL objects (gl_renderer.cpp)

 private:
  explicit GlRenderer(std::unique_ptr<State> state);
  std::unique_ptr<State> state_;
};

}  // namespace clearroute
