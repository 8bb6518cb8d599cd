// Stage "extract_terrain_landmarks": the terrain landmarks of Takahashi et al. 2006, Sec. 4.2 —
// points on the silhouettes of the Gaussian pre-filtered terrain mesh as seen from a fixed set of
// view directions over the viewing hemisphere, each tagged with the directions in which it lies on
// a silhouette. Stored with the tile, they let the runtime take the landmarks of any view
// without computing silhouettes (the paper's "retrieve the extracted terrain landmarks
// immediately"); because the set does not depend on the view, landmarks stay put between frames.
//
// A silhouette edge for a direction d is a mesh edge between a triangle facing the camera and
// one facing away (the "border edges between visible and invisible faces" of Sec. 4.2).
//
// Departures from the paper, and why:
//  - View directions, not viewpoints: a bake tile does not know where the camera will be, and
//    for a camera far compared with a landmark's neighbourhood the silhouette there only depends
//    on the direction from the eye. The directions cover the elevation band a navigation camera
//    uses (SilhouetteOptions), not the whole hemisphere.
//  - The "Gaussian-like filter [20]" is a truncated separable Gaussian on the heights; a smoothed
//    vertex moves along the tileset ENU up (0, 0, 1), not its own geodetic up: the two differ by
//    less than 0.5 degrees over a region, which moves a silhouette far less than the ~10 degree
//    spacing of the sampled directions does. Likewise the elevation of a direction is measured
//    against the tileset's horizon. At the
//    grid's outer edge the filter continues the terrain by point reflection (smoothHeights).
//  - The paper does not say how landmarks are picked from the silhouette edges. We thin the
//    edge midpoints to a minimum spacing with a local rule (extractTerrainLandmarks) so that
//    every tile computes the same landmarks wherever windows overlap, and keep one set of
//    landmarks for all directions, each carrying the OR of the directions found in its cell.
#pragma once

#include <array>
#include <cstdint>
#include <span>
#include <vector>

namespace clearroute::bake {

/// Parameters of the landmark extraction. They are part of the stored format: the runtime must
/// use the same directionCount and elevation band to interpret the view masks.
struct SilhouetteOptions {
  /// Number of sampled view directions, 1..128. 128 fills the 128-bit view mask (16 bytes per
  /// landmark, the most two 64-bit XORs per edge test) and samples the default band with
  /// nearest neighbours 8 to 14 degrees apart, so any view is within ~7 degrees of a sample.
  int directionCount = 128;
  /// Lowest camera pitch below the horizon, degrees, in [0, 90]. Navigation views look down by
  /// at least about this much; lower views make nearly every ridge a silhouette.
  double minElevationDeg = 10;
  /// Highest camera pitch below the horizon, degrees, >= minElevationDeg and < 90. A silhouette
  /// at pitch e needs a slope steeper than tan(e) (3.7 at 75 degrees), which smoothed 50 m DEMs
  /// hardly have, and a camera that steep sees no occlusions.
  double maxElevationDeg = 75;
  /// Standard deviation of the Gaussian pre-filter, metres, >= 0 (0: none). 3 cells at the
  /// default 50 m grid: removes cell-scale noise that breaks silhouettes into fragments (the
  /// paper's "globally smooth silhouette lines") but keeps ridges of a few hundred metres.
  double smoothingSigmaM = 150;
  /// Minimum horizontal distance between two landmarks, metres, > 0. 2 cells at the default
  /// grid: the deformation (Sec. 6) cannot honour constraints closer than the mesh resolution,
  /// and it bounds a tile's landmarks to about one per minSpacing^2.
  double minSpacingM = 100;
};

/// The sampled view directions, unit vectors in the tileset ENU frame (east, north, up), each the
/// direction the camera looks (from the eye towards the terrain, so its up component is < 0 for
/// a positive elevation). Deterministic: a pure function of the options. Throws
/// std::invalid_argument for options outside the documented ranges.
///
/// Bit k of a view mask is direction k, so this mapping is part of the stored tile format:
///  - n = directionCount, e0 = minElevation, e1 = maxElevation (radians).
///  - Rings: R = 1 when e1 == e0, else R = clamp(round((e1 - e0) / sqrt(A / n)), 1, n) with
///    A = 2 pi (sin e1 - sin e0) the band's solid angle, so that ring spacing matches the mean
///    spacing of the directions. Ring r (0..R-1, lowest first) is at the centre of its sub-band:
///    e_r = e0 + (r + 1/2) (e1 - e0) / R.
///  - Ring r gets n_r directions, proportional to cos(e_r) (the circumference of the ring):
///    n_r = floor(q_r) with q_r = n cos(e_r) / sum_s cos(e_s), and the remainder handed out one
///    each to the rings of largest q_r - n_r (ties: lower ring first). Sum n_r = n exactly;
///    a ring may get none when n is small.
///  - Directions are numbered ring by ring from r = 0; inside ring r, direction m (0..n_r-1) has
///    compass azimuth a = 2 pi (m + (r odd ? 1/2 : 0)) / n_r, clockwise from north (odd rings
///    are staggered by half a step), and is (cos e_r sin a, cos e_r cos a, -sin e_r).
std::vector<std::array<double, 3>> sampleViewDirections(const SilhouetteOptions& options);

/// A rectangle of grid vertices handed to extractTerrainLandmarks. Vertex (x, y) of the window is
/// global grid vertex (i0 + x, j0 + y) (plan_grid.h: i east, j north), stored at y * width + x.
struct TerrainWindow {
  int width = 0, height = 0;  ///< vertices; >= 2 each for any triangle
  int i0 = 0, j0 = 0;         ///< global grid index of window vertex (0, 0), the south-west corner
  double spacingM = 0;        ///< grid step, metres (GridPlan::spacingM)
  std::span<const double> heightM;  ///< width * height heights, metres, row-major from the south-west, rows go north
  std::span<const double> enu;      ///< 3 * width * height: xyz per vertex, tileset ENU metres, same order
};

/// One landmark: the midpoint of a silhouette edge, the representative of its thinning cell.
struct TerrainLandmark {
  /// (uint64(cellY) << 32) | cellX of its thinning cell (extractTerrainLandmarks): the same in
  /// every tile and every bake with the same grid and options.
  std::uint64_t id = 0;
  std::array<double, 3> enu{};  ///< tileset ENU metres, on the ORIGINAL (unsmoothed) mesh: the mean of the edge's ends
  double gridI = 0, gridJ = 0;  ///< fractional global grid coordinates (vertex (i, j) is at (i, j))
  /// Bit k (word k / 32, bit k % 32) set: a silhouette for view direction k
  /// (sampleViewDirections) crosses this landmark's thinning cell, and for at least one set bit
  /// this very edge is a silhouette edge. Bits >= directionCount are zero.
  std::array<std::uint32_t, 4> viewMask{};
};

/// Radius, in grid cells, of the truncated Gaussian kernel: ceil(3 sigma / spacing), 0 without
/// smoothing. Pure.
int smoothingRadiusCells(double smoothingSigmaM, double spacingM);

/// Gaussian pre-filter of a row-major width x height field: separable (rows then columns),
/// kernel exp(-k^2 / (2 s^2)) with s = sigma / spacing cells, truncated at smoothingRadiusCells
/// and normalised to sum 1. Past its edges the field is continued by point reflection through the
/// edge sample (f(-k) = 2 f(0) - f(k)), so that planes stay planes: clamping would flatten a
/// slope into a shelf within 3 sigma of the grid's edge and make a fake silhouette there (a
/// departure from plain clamping, which gave such landmarks on a tilted plane). Each output is a
/// sum over the taps in a fixed order, so a value at least the radius away from the field's
/// edges is bit-identical in every field that holds its neighbourhood. Pure.
std::vector<double> smoothHeights(std::span<const double> heightM, int width, int height, double smoothingSigmaM,
                                  double spacingM);
/// The same into `out`, with `rows` as scratch: both reuse their storage (no allocation once
/// they have held a field this large). Pure apart from the two buffers.
void smoothHeights(std::span<const double> heightM, int width, int height, double smoothingSigmaM, double spacingM,
                   std::vector<double>& rows, std::vector<double>& out);

/// Silhouette masks of the edges of a width x height vertex grid mesh, triangulated as the bake
/// does (build_mesh.cpp): cell (c, r) with v00 = r * width + c, v10 = v00 + 1, v01 = v00 + width,
/// v11 = v01 + 1 has triangles A = (v00, v10, v01) and B = (v10, v11, v01), counter-clockwise seen
/// from above. A triangle faces direction k when dot(normal, dir_k) < 0; an edge's mask is the
/// XOR of its two triangles' facing masks (bit set: one faces the camera, the other does not).
struct EdgeSilhouetteMasks {
  int width = 0, height = 0;  ///< the vertex grid
  /// Per edge slot, bits 0..63 (lo) and 64..127 (hi) of the mask. Slot 3 * (r * (width - 1) + c)
  /// + e of cell (c, r): e = 0 its diagonal v10-v01 (between A and B of the cell), e = 1 its
  /// south edge v00-v10 (A of (c, r), B of (c, r - 1)), e = 2 its west edge v00-v01 (A of (c, r),
  /// B of (c - 1, r)). South edges of row 0 and west edges of column 0 are border edges: always 0.
  std::vector<std::uint64_t> lo, hi;
  std::int64_t interiorEdges = 0;  ///< edges shared by two triangles: the slots that are not border edges
};

/// Computes EdgeSilhouetteMasks for vertex positions `positionsEnu` (xyz per vertex, metres, any
/// right-handed frame with up = +z; row-major from the south-west) and `directions` (at most 128,
/// in the same frame; need not be unit). Cost: 2 triangles x directions dot products per cell,
/// vectorised over the triangles of a row; no branch per direction. Pure.
EdgeSilhouetteMasks silhouetteEdgeMasks(std::span<const double> positionsEnu, int width, int height,
                                        std::span<const std::array<double, 3>> directions);
/// The same into `out`, reusing its storage.
void silhouetteEdgeMasks(std::span<const double> positionsEnu, int width, int height,
                         std::span<const std::array<double, 3>> directions, EdgeSilhouetteMasks& out);

/// The margin, in grid cells, that a window needs around an owned region for
/// extractTerrainLandmarks to return exactly what it would return from the whole grid:
///   smoothingRadiusCells (exact smoothed heights) + 1 (both triangles of an edge)
///   + ceil(4 * minSpacing / spacing) (the thinning cell of an owned point reaches one cell out
///     of the region, and its keep/drop decision depends on cells up to three cells further).
/// 9 + 1 + 8 = 18 with the defaults at 50 m. Pure.
int terrainLandmarkMarginCells(const SilhouetteOptions& options, double spacingM);

/// Terrain landmarks owned by the global grid region [ownI0, ownI1) x [ownJ0, ownJ1) (half-open in
/// fractional grid coordinates; the caller passes ownI1 = grid width for the last tile column, so
/// every landmark has exactly one owning tile), sorted by id.
///
/// The window must hold every grid vertex of [ownI0 - m, ownI1 + m] x [ownJ0 - m, ownJ1 + m] that
/// exists in the grid, m = terrainLandmarkMarginCells. The result is then a function of the grid
/// alone, bit for bit, whichever window it came from; near the grid's outer edge the Gaussian
/// reflects at that edge in every window alike. With a smaller margin landmarks near the region's
/// border may differ between tiles.
///
/// Steps: (1) smoothHeights; smoothed position = enu + (smoothed - original height) * (0, 0, 1).
/// (2-4) silhouetteEdgeMasks of the smoothed mesh for sampleViewDirections. (5) Candidates: the
/// midpoints of edges with a non-zero mask, on the original mesh. (6) Thinning, local and
/// deterministic:
///  - Candidates are binned into square thinning cells of side minSpacing in global grid
///    coordinates: cellX = floor(gridI / s), cellY = floor(gridJ / s), s = minSpacing / spacing.
///  - Each cell keeps one representative: the candidate with most directions set, then nearest to
///    the cell centre, then smallest (gridJ, gridI). Its mask is the OR of all the cell's masks.
///  - Representatives are kept or dropped in four sweeps by the parity of (cellX, cellY): (0, 0),
///    (1, 0), (0, 1), (1, 1). A representative is dropped when one kept in an earlier sweep in the
///    8 neighbouring cells is closer than minSpacing (horizontally, in grid coordinates); the first
///    sweep keeps all (same-parity cells are a whole cell apart).
///    Departure from a priority-based suppression: that leaves gaps wherever drops chain (each
///    representative dropped by a neighbour that is itself dropped); the sweep yields a maximal
///    set: kept landmarks are at least minSpacing apart, and every candidate lies within
///    (1 + sqrt 2) minSpacing of one, with a dependency reach of three cells.
/// Throws std::invalid_argument for bad options or spans of the wrong size. Pure, thread-safe.
std::vector<TerrainLandmark> extractTerrainLandmarks(const TerrainWindow& window, int ownI0, int ownJ0, int ownI1,
                                                     int ownJ1, const SilhouetteOptions& options);

/// A thinning cell's representative while candidates are binned (extractTerrainLandmarks, step 6).
struct ThinningCell {
  std::uint64_t orLo = 0, orHi = 0;  ///< OR of the cell's candidate masks
  int count = -1;                    ///< directions of the representative; -1: no candidate yet
  double dist2 = 0;                  ///< its squared distance to the cell centre, grid units
  int gi2 = 0, gj2 = 0;              ///< its doubled global grid coordinates (unique per edge)
  std::size_t va = 0, vb = 0;        ///< its edge's window vertices
  enum : std::uint8_t { kEmpty, kOpen, kKept, kDropped } state = kEmpty;
};

/// The storage of one extractTerrainLandmarks call, kept between calls by one thread (a bake
/// worker): with it, steady-state calls allocate only row-sized scratch and their result, where
/// fresh buffers of a 256-cell tile's window (about 11 MB) can cost a page fault per 4 KB page
/// each time (docs/design/bake-throughput.md). `heightM` and `enu` are free for the caller to build its
/// TerrainWindow in. Not thread-safe: one per thread.
struct TerrainLandmarkWorkspace {
  std::vector<double> heightM, enu;  ///< the caller's window, if it likes
  std::vector<double> rows, smoothed, positions;
  EdgeSilhouetteMasks masks;
  std::vector<ThinningCell> cells;
};

/// extractTerrainLandmarks with its storage in `workspace`; the same result, bit for bit.
std::vector<TerrainLandmark> extractTerrainLandmarks(const TerrainWindow& window, int ownI0, int ownJ0, int ownI1,
                                                     int ownJ1, const SilhouetteOptions& options,
                                                     TerrainLandmarkWorkspace& workspace);

}  // namespace clearroute::bake
