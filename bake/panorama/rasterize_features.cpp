// The feature map f of Degener & Klein 2009 (Sec. 3) from feature polylines (the runtime's
// rasterizePolylines, terrain_grid.h), and clipping features to the region.
#include "panorama_features.h"

#include <algorithm>
#include <cmath>

namespace clearroute::panorama {
namespace {

using P = std::array<double, 2>;

// Liang-Barsky: the parameter interval of a + t (b - a), t in [0, 1], inside the box.
bool clipSegment(const P& a, const P& b, double xmax, double ymax, double& t0, double& t1) {
  t0 = 0;
  t1 = 1;
  const double d[2] = {b[0] - a[0], b[1] - a[1]};
  const double lo[2] = {0, 0}, hi[2] = {xmax, ymax};
  for (int k = 0; k < 2; ++k) {
    if (d[k] == 0) {
      if (a[k] < lo[k] || a[k] > hi[k]) return false;
      continue;
    }
    double ta = (lo[k] - a[k]) / d[k], tb = (hi[k] - a[k]) / d[k];
    if (ta > tb) std::swap(ta, tb);
    t0 = std::max(t0, ta);
    t1 = std::min(t1, tb);
  }
  return t0 <= t1;
}

}  // namespace

const char* featureKindName(FeatureKind kind) {
  switch (kind) {
    case FeatureKind::Route: return "route";
    case FeatureKind::Road: return "road";
    case FeatureKind::Piste: return "piste";
    case FeatureKind::Lift: return "lift";
    case FeatureKind::File: return "file";
  }
  return "file";
}

std::vector<float> rasterizeFeatures(int nx, int ny, std::span<const GridFeature> features, double falloffCells) {
  std::vector<WeightedPolyline> lines;
  lines.reserve(features.size());
  for (const GridFeature& feature : features) lines.push_back({feature.weight, feature.ij});
  return rasterizePolylines(nx, ny, lines, falloffCells);
}

std::vector<GridFeature> clipToGrid(std::span<const GridFeature> features, int nx, int ny) {
  std::vector<GridFeature> out;
  const double xmax = nx - 1, ymax = ny - 1;
  for (const GridFeature& feature : features) {
    GridFeature piece{feature.kind, feature.weight, feature.name, {}};
    auto flush = [&] {
      if (piece.ij.size() >= 2) out.push_back(piece);
      piece.ij.clear();
    };
    for (std::size_t k = 0; k + 1 < feature.ij.size(); ++k) {
      const P& a = feature.ij[k];
      const P& b = feature.ij[k + 1];
      double t0 = 0, t1 = 0;
      if (!clipSegment(a, b, xmax, ymax, t0, t1)) {
        flush();
        continue;
      }
      const P s{a[0] + t0 * (b[0] - a[0]), a[1] + t0 * (b[1] - a[1])};
      const P e{a[0] + t1 * (b[0] - a[0]), a[1] + t1 * (b[1] - a[1])};
      if (t0 > 0) flush();  // entered the grid here: a new piece
      if (piece.ij.empty()) piece.ij.push_back(s);
      piece.ij.push_back(e);
      if (t1 < 1) flush();  // leaves the grid
    }
    flush();
  }
  return out;
}

}  // namespace clearroute::panorama
