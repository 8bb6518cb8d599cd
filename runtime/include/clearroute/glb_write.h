// clearroute runtime: writing a scene (terrain meshes, coloured polylines, a camera) as an
// uncompressed glTF 2.0 binary (GLB), for inspection in any glTF viewer: the deformed region of
// clearroute-panorama, or snapshots of clearroute-drive.
//
// Frames: every input position is in the tileset ENU frame (metres, z up; geodesy.h). The file
// stores them in glTF's y-up convention exactly as the tile format does (tile.h,
// schemas/tile-format.md): glTF (x, y, z) = (east, up, -north). Normals are rotated the same way.
// Texture coordinates use the glTF convention (u right, v DOWN the image), as TileMesh and
// RenderMesh do, and are written unchanged.
//
// The camera: glTF cameras look down their node's local -z with +y up, which is exactly the
// OpenGL eye frame of CameraView::view (projection.h). So the node's matrix (camera -> glTF world) is
// C * inverse(view), where inverse(view) takes eye to ENU and C is the ENU -> glTF rotation
// above (rows (1,0,0), (0,0,1), (0,-1,0)). The projection is read back from CameraView::projection:
// a gluPerspective matrix gives a perspective camera (yfov, aspectRatio, znear, zfar), a glOrtho
// matrix (projection[11] == 0) an orthographic one (xmag, ymag, znear, zfar). Only symmetric
// frusta are representable in glTF; anything else is an error.
//
// The GLB container itself (header, chunks, padding) is glb.h's composeGlb.
// Thread-safety: pure functions of their arguments (writeSceneGlb touches only its own files);
// any number of threads may call them on distinct paths.
#pragma once

#include <clearroute/format_export.h>
#include <clearroute/projection.h>
#include <clearroute/geodesy.h>
#include <clearroute/result.h>

#include <array>
#include <cstdint>
#include <filesystem>
#include <optional>
#include <span>
#include <string>
#include <vector>

namespace clearroute {

/// A triangle mesh, borrowed (spans must outlive the call). Vertex i: positions[3i..3i+2] (ENU
/// metres), normals[3i..3i+2] (unit, ENU; optional: empty for none), texcoords[2i..2i+1] (glTF uv,
/// v down; optional). indices: triples, counter-clockwise seen from the front (from above for
/// terrain; the ENU -> glTF rotation keeps the winding). texturePng: PNG bytes of the base-colour
/// image (optional; needs texcoords). Without a texture the mesh gets `baseColor`.
struct GlbMeshInput {
  std::string name;
  std::span<const float> positions;
  std::span<const float> normals;
  std::span<const float> texcoords;
  std::span<const std::uint32_t> indices;
  std::span<const std::uint8_t> texturePng;
  std::array<float, 4> baseColor{0.8f, 0.8f, 0.75f, 1.0f};  ///< linear RGBA, used without a texture
  bool unlit = false;  ///< KHR_materials_unlit: show the texture as is (it already carries a hillshade)
};

/// Polylines drawn as one LINES primitive in one colour (glTF has no line width).
struct GlbLinesInput {
  std::string name;
  std::vector<std::vector<Enu>> polylines;  ///< ENU metres; polylines of fewer than 2 points are skipped
  std::array<float, 4> color{0.86f, 0.08f, 0.08f, 1.0f};  ///< linear RGBA; default the route's red (render.h)
};

/// What one GLB holds. Every mesh and line set becomes its own node of the one scene.
struct GlbScene {
  std::vector<GlbMeshInput> meshes;
  std::vector<GlbLinesInput> lines;
  std::optional<CameraView> camera;  ///< becomes a camera node (see the header comment)
  std::string cameraName = "camera";
};

/// The glTF camera read from a CameraView's projection (metres, radians).
struct GlbCameraParameters {
  bool orthographic = false;
  double yfovRad = 0, aspectRatio = 0;  ///< perspective only
  double xmag = 0, ymag = 0;            ///< orthographic only: half the view's width and height, metres
  double znear = 0, zfar = 0;           ///< metres, 0 < znear < zfar
};

/// Decodes a gluPerspective or glOrtho matrix. Errors: a matrix of neither form (off-centre,
/// skewed, non-finite, or with non-positive extents / clip distances).
CLEARROUTE_FORMAT_EXPORT Result<GlbCameraParameters> cameraParameters(const Mat4& projection);

/// The camera node's matrix: C * inverse(view), column-major (glTF node.matrix). `view` must be
/// rigid (lookAt makes it so).
CLEARROUTE_FORMAT_EXPORT Mat4 cameraNodeMatrix(const Mat4& view);

/// The whole GLB file in memory. Errors: mismatched attribute lengths, out-of-range indices, a
/// texture without texcoords, non-finite positions, an unrepresentable camera, an empty scene.
CLEARROUTE_FORMAT_EXPORT Result<std::vector<std::uint8_t>> composeSceneGlb(const GlbScene& scene);

/// composeSceneGlb, written atomically: to a temporary file beside `path`, then renamed over it,
/// so readers never see a partial file. Errors: as composeSceneGlb, or the file cannot be
/// written (the message names the path). Never throws.
CLEARROUTE_FORMAT_EXPORT ErrorList writeSceneGlb(const std::filesystem::path& path, const GlbScene& scene);

}  // namespace clearroute
