// clearroute-panorama: the vector features a panorama must show (Degener & Klein 2009, Sec. 3:
// the feature map f : Omega_A -> [0, 1]), read from OSM or GeoJSON and rasterised onto the
// region's grid with importance weights by kind and a falloff.
//
// Frames: features are read in WGS84 (longitude, latitude degrees) and kept, once projected, as
// fractional REGION GRID coordinates (i east, j north, in vertex units: vertex (i, j) of the
// region at integer (i, j)), so the same feature can be placed on the undeformed and on the
// deformed surface (panorama_region.h, surfacePoint). Heights are not read: features are draped.
//
// Thread-safety: every function is reentrant (readers open their own file and GDAL dataset).
#pragma once

#include <clearroute/terrain_grid.h>

#include <array>
#include <filesystem>
#include <span>
#include <string>
#include <vector>

namespace clearroute::panorama {

enum class FeatureKind { Route, Road, Piste, Lift, File };

/// "route", "road", "piste", "lift", "file". Pure.
const char* featureKindName(FeatureKind kind);

/// Importance weights by kind (f on the line itself). Defaults: the route, pistes, lifts and
/// user files are what the panorama is made for (1); roads are context, so a major road weighs
/// 0.6 and a minor one 0.3, enough to keep them visible without letting them dominate.
struct FeatureWeights {
  double route = 1.0;
  double piste = 1.0;
  double lift = 1.0;
  double file = 1.0;          ///< a GeoJSON feature without an "importance" property in [0, 1]
  double majorRoad = 0.6;     ///< motorway, trunk, primary, secondary (and their links)
  double minorRoad = 0.3;     ///< every other highway class
};

/// One feature polyline in WGS84.
struct GeoFeature {
  FeatureKind kind = FeatureKind::File;
  double weight = 1;           ///< importance in (0, 1]
  std::string name;            ///< for messages and the metrics (OSM name, or "way 123")
  std::vector<std::array<double, 2>> lonLat;  ///< degrees, at least 2 points
};

/// One feature polyline in region grid coordinates (see the header comment).
struct GridFeature {
  FeatureKind kind = FeatureKind::File;
  double weight = 1;
  std::string name;
  std::vector<std::array<double, 2>> ij;
};

/// Ways tagged piste:type (any value; areas included as their outline) and/or aerialway (any
/// value except station / pylon, which are points), read with the bake's OSM way reader
/// (bake::readOsmWays, read_roads.h). Way node refs without a node in the file are dropped, and so
/// is a way left with fewer than 2 points. Throws bake::BakeError (a std::runtime_error) naming the
/// file, stage "panorama_features", when it is missing or cannot be read.
std::vector<GeoFeature> readOsmFeatures(const std::filesystem::path& path, bool pistes, bool lifts,
                                        const FeatureWeights& weights);

/// Every LineString, MultiLineString, Polygon or MultiPolygon (outer rings) of every layer of an
/// OGR vector file (GeoJSON ...), reprojected to WGS84. A numeric "importance" attribute in
/// (0, 1] sets the weight; otherwise weights.file. Throws std::runtime_error naming the file.
std::vector<GeoFeature> readVectorFeatures(const std::filesystem::path& path, const FeatureWeights& weights);

/// Falloff of the feature map around a line, grid cells: clearroute::kDefaultFalloffCells
/// (terrain_grid.h), shared with the runtime's route feature map.
using clearroute::kDefaultFalloffCells;

/// The feature map on an nx x ny grid (row-major, index j * nx + i), in [0, 1]. Features outside
/// the grid contribute only where they come within `falloffCells` of a vertex (the runtime's
/// rasterizePolylines, terrain_grid.h, with each feature's weight). Pure.
std::vector<float> rasterizeFeatures(int nx, int ny, std::span<const GridFeature> features,
                                     double falloffCells = kDefaultFalloffCells);

/// The parts of `features` inside [0, nx-1] x [0, ny-1]: every polyline is cut where it leaves
/// the grid (crossing points are interpolated), pieces of fewer than 2 points dropped. Pure.
std::vector<GridFeature> clipToGrid(std::span<const GridFeature> features, int nx, int ny);

}  // namespace clearroute::panorama
