// clearroute runtime: the deterministic CPU reference renderer.
//
// It is the product's measuring instrument (route visibility, visibility.h) and the picture of
// Takahashi et al. 2006, Sec. 3.1: textured, Lambert-shaded terrain, the route as thick red lines,
// other roads grey, past positions light blue, the car as a green wedge. Exactness over features:
// z-buffered triangles with perspective-correct texture coordinates, homogeneous near-plane
// clipping and the top-left fill rule on a 1/256-pixel fixed-point grid (adjacent triangles never
// double-cover a pixel or leave a gap). Single-threaded and free of floating-point reordering
// tricks, so the same inputs give the same bytes on every run.
//
// Frames and conventions:
//   World   the tileset ENU frame (geodesy.h), metres, z up.
//   Eye     OpenGL eye space: the camera at the origin looking down -z, y up, metres.
//   Clip    OpenGL clip space; NDC = clip.xyz / clip.w, NDC z in [-1, 1] from near to far.
//   Screen  pixels: x right, y DOWN, row 0 at the top, pixel (i, j) has its centre at
//           (i + 0.5, j + 0.5). Depth buffers hold NDC z mapped to [0, 1] (1 = far / empty).
// Matrices are 4x4, column-major (element (row r, column c) at index c * 4 + r), as in OpenGL.
// Projections may be perspective or orthographic (bottom row 0 0 0 1, clip w = 1): clipping,
// depth and the attribute interpolation are written in homogeneous terms and hold for both.
// The camera types (Mat4, CameraView, lookAt, perspective, ScreenPoint, projectToScreen, boxInView)
// are projection.h's, the image type and its PNG codec image.h's; the renderer reads CameraView's view, projection, width and height only.
//
// Thread-safety: every function is reentrant. Functions writing a FrameBuffers must not be called
// concurrently on the same FrameBuffers; distinct buffers may be rendered in parallel.
// Bad data (out-of-range indices, short attribute arrays, NaNs) never throws: it is skipped.
#pragma once

#include <clearroute/render_export.h>
#include <clearroute/geodesy.h>
#include <clearroute/image.h>
#include <clearroute/projection.h>
#include <clearroute/result.h>

#include <array>
#include <cstdint>
#include <span>
#include <string>
#include <vector>

namespace clearroute {

/// Depth-buffer value ([0, 1], as stored in FrameBuffers::depth) of the world point `p` moved
/// `biasM` metres towards the eye along its line of sight (a bias in metres, whatever the
/// distance; for an orthographic projection, clip w = 1, the line of sight is parallel to the
/// view axis). Points at or behind the near plane after the move give 0 (nearest). Pure.
CLEARROUTE_RENDER_EXPORT double biasedDepth01(const CameraView& camera, const Enu& p, double biasM);

/// A triangle mesh to draw, borrowed (spans must outlive the call). Vertex i has position
/// positions[3i..3i+2] (ENU metres), normal normals[3i..3i+2] (unit, ENU; optional: without it
/// the mesh is unshaded), texcoords[2i..2i+1] (glTF convention: u right, v DOWN the image;
/// optional). Triangles are index triples, counter-clockwise seen from the front (from above
/// for terrain, as in tile.h). texture may be null (the mesh then has ShadingOptions::baseColor).
struct MeshClusters;
struct RenderMesh {
  std::span<const float> positions;
  std::span<const float> normals;
  std::span<const float> texcoords;
  std::span<const std::uint32_t> indices;
  const Image* texture = nullptr;
  /// Optional (buildMeshClusters(indices)): lets renderTerrain skip whole groups of triangles
  /// outside the view without transforming their vertices. Same pixels with or without it; it is
  /// ignored when it was built from an index buffer of another size.
  const MeshClusters* clusters = nullptr;
};

/// Consecutive runs of a mesh's triangles with the distinct vertices each run uses. Derived from
/// the indices only, never from positions, so one build serves every frame while the positions
/// change (deformed terrain): renderTerrain bounds each run's vertices as they are in that call
/// and skips the run when its box lies wholly outside one frustum plane, which is then true of
/// every triangle in it. Triangles keep their order, so the image is bit-identical. Plain value.
struct MeshClusters {
  std::size_t indexCount = 0;                ///< indices.size() of the buffer it was built from
  std::vector<std::uint32_t> firstTriangle;  ///< run c: triangles [firstTriangle[c], firstTriangle[c + 1])
  std::vector<std::uint32_t> firstVertex;    ///< run c: vertices[firstVertex[c] .. firstVertex[c + 1])
  std::vector<std::uint32_t> vertices;       ///< distinct vertex indices of each run, ascending
};

/// Triangles per run of buildMeshClusters. Tiles coded with Draco's sequential connectivity (the
/// bake's default) keep the bake's row order, so a run of 64 is a strip of 32 cells of one row;
/// edgebreaker tiles walk the surface, so a run is a compact patch. Both render in the same time
/// (bench_drive_render: 6.7-6.85 ms a frame on either bake). On the Andorra drive
/// about 6,000 of a frame's 370,000 triangles survive frustum rejection; with clusters a frame
/// renders in about 0.77x the time (tests/bench/bench_drive_render.cpp).
inline constexpr std::size_t kClusterTriangles = 64;

/// Splits the triangles (index triples) into runs of kClusterTriangles. Pure; O(indices).
CLEARROUTE_RENDER_EXPORT MeshClusters buildMeshClusters(std::span<const std::uint32_t> indices);

/// Terrain shading. Lambert per vertex from the mesh's normals (Gouraud, interpolated
/// perspective-correctly): shade = ambient + (1 - ambient) * max(0, n . sun), times the
/// bilinearly sampled texture (clamped to the edge). The default sun comes from the north-west
/// (azimuth 315 deg) at 45 deg elevation, the cartographic hillshade convention, so relief reads
/// the way it does on maps and in the baked textures.
struct ShadingOptions {
  Rgb8 sky{170, 200, 235};        ///< background colour
  Rgb8 baseColor{200, 200, 190};  ///< colour of untextured meshes
  std::array<double, 3> sunDirection{-0.5, 0.5, 0.70710678118654752};  ///< ENU, towards the sun, unit
  double ambient = 0.35;          ///< in [0, 1]; 1 disables shading
  bool cullBackFaces = true;      ///< skip triangles seen from behind (never visible on terrain)
};

/// Colour and depth. depth has width * height entries, row-major from the top, values in
/// [0, 1] (NDC z mapped, 1 = far / empty).
struct FrameBuffers {
  Image color;
  std::vector<float> depth;
};

/// Largest viewport side, pixels. Cameras with a larger (or non-positive) width or height give
/// empty buffers, and every drawing call on them does nothing.
inline constexpr int kMaxViewportPx = 8192;

/// Sizes the buffers to the camera's viewport and clears them to the sky colour and depth 1.
CLEARROUTE_RENDER_EXPORT void clearFrame(const CameraView& camera, FrameBuffers& frame, const ShadingOptions& shading);

/// Clears the frame (clearFrame) and draws the meshes, z-buffered: a pixel takes the nearest
/// surface, on exact depth ties the first drawn. Triangles are clipped against the near plane in
/// homogeneous space (clip z >= -w, i.e. eye distance >= near for perspective()), so geometry
/// behind the camera never wraps around; parts beyond the far plane are not drawn. Keeps
/// per-thread scratch memory (the projected vertices) between calls, so steady frames do not
/// allocate.
CLEARROUTE_RENDER_EXPORT void renderTerrain(const CameraView& camera, std::span<const RenderMesh> meshes, FrameBuffers& frame,
                   const ShadingOptions& shading);

/// The distant layer of a view to the horizon (frameTiles' tiles beyond the level-0 area,
/// tile_cache.h): meshes drawn with a camera of their own depth range (withDepthRange,
/// projection.h), the frame's camera but for its near and far planes.
struct DistantLayer {
  CameraView camera;
  std::span<const RenderMesh> meshes;
};

/// Clears the frame, draws `distant` with its camera, clears the depth to 1 and draws `meshes`
/// with `camera` as renderTerrain does: where the near meshes cover a pixel, its colour and depth
/// are renderTerrain's; elsewhere the distant layer's colour shows (its depth stays 1, so what is
/// tested against the depth buffer, such as the route's visibility, sees the near layer only).
/// The near meshes are in front of the distant ones wherever both cover a pixel (the area they
/// cover holds the eye). Same scratch memory as renderTerrain.
CLEARROUTE_RENDER_EXPORT void renderTerrain(const CameraView& camera, std::span<const RenderMesh> meshes,
                                            const DistantLayer& distant, FrameBuffers& frame,
                                            const ShadingOptions& shading);

/// A point drawn on the terrain (a draped route or road) is tested against the depth buffer with
/// a bias of depthBiasM metres plus this many pixels' worth of the terrain's eye-depth change per
/// pixel at its pixel (terrainDepthSlopeM): the slope-scaled offset GPUs apply to decals. Why: the
/// depth buffer holds the surface at pixel centres only, and at grazing angles (a flattened slope
/// kilometres away) one pixel spans 40 m of depth, so between pixel centres a kinked surface is
/// off its bilinear interpolation by metres and a route lying on it reads as hidden with a fixed
/// 2 m bias. A quarter pixel: a route less than a quarter pixel behind a silhouette is not seen
/// as hidden either. The measurements: docs/design/occlusion-free.md.
inline constexpr double kDefaultDepthSlopeBiasPx = 0.25;

/// A polyline drawn as a thick line: every pixel whose centre is within widthPx / 2 of the
/// projected polyline is painted (so joins and ends are round). depthTested: a pixel is painted
/// only where the line, moved depthBiasM metres towards the eye, is not behind the depth buffer
/// (so a route behind a ridge is hidden, while a route draped on the terrain, which the mesh's
/// triangles may cover by a metre or two, is not). The test is made at the nearest point of the
/// centre line with terrainDepthAt, so the whole width of the line shows or hides together, just
/// as the visibility metric (visibility.h) decides. The bias grows with the terrain's depth change
/// per pixel there (depthSlopeBiasPx, kDefaultDepthSlopeBiasPx says why). Lines do not write depth.
struct RenderLine {
  std::vector<Enu> points;  ///< ENU metres
  Rgb8 rgb{220, 20, 20};
  double widthPx = 6;
  bool depthTested = true;
  double depthBiasM = 2.0;  ///< metres along the line of sight
  double depthSlopeBiasPx = kDefaultDepthSlopeBiasPx;  ///< plus this many pixels of terrainDepthSlopeM
};

/// Draws the lines in order over the frame (which renderTerrain filled). Segments are clipped
/// against the near plane.
CLEARROUTE_RENDER_EXPORT void drawLines(const CameraView& camera, std::span<const RenderLine> lines, FrameBuffers& frame);

/// The car: a green wedge (flat triangle in the horizontal plane at position.u) pointing along
/// headingRad (camera.h's convention: radians from east towards north, 0 = east, pi / 2 = north),
/// kCarLengthM long and kCarWidthM wide,
/// its centroid at `position` (ENU metres). Drawn on top of everything, depth not written.
inline constexpr double kCarLengthM = 40;
inline constexpr double kCarWidthM = 24;
inline constexpr Rgb8 kCarColor{20, 200, 40};
CLEARROUTE_RENDER_EXPORT void drawCar(const CameraView& camera, const Enu& position, double headingRad, FrameBuffers& frame);

/// Depth-buffer value ([0, 1]) at screen point (x, y) (pixels, Screen frame), interpolated
/// bilinearly between the four pixel centres around it (clamped at the border): exact on planar
/// surfaces, where the nearest pixel's value would be half a pixel's depth gradient off (hundreds
/// of metres at grazing angles kilometres away). Across a silhouette it blends the two depths.
/// 1 (far / empty) outside the viewport or for buffers of the wrong size.
CLEARROUTE_RENDER_EXPORT float terrainDepthAt(const FrameBuffers& frame, double x, double y);

/// The terrain's eye-depth change per pixel at screen point (x, y) (metres per pixel): at the pixel
/// holding (x, y), per screen axis the smaller of the two one-sided differences to the
/// neighbouring pixels (so a silhouette beside the pixel does not count), the larger of the two
/// axes. Empty pixels (depth 1) are skipped; 0 where no neighbour has terrain, outside the
/// viewport or for buffers of the wrong size.
CLEARROUTE_RENDER_EXPORT double terrainDepthSlopeM(const CameraView& camera, const FrameBuffers& frame, double x, double y);

/// The bias (metres along the line of sight) a point drawn on the terrain at screen point (x, y)
/// is tested with: biasM + slopeBiasPx * terrainDepthSlopeM (see kDefaultDepthSlopeBiasPx).
CLEARROUTE_RENDER_EXPORT double drapedDepthBiasM(const CameraView& camera, const FrameBuffers& frame, double x, double y, double biasM,
                        double slopeBiasPx);

}  // namespace clearroute
