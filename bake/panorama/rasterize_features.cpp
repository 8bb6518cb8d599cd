// The feature map f of Degener & Klein 2009 (Sec. 3) from feature polylines: distance to the
// nearest segment, a linear falloff, max-combined.
#include "panorama_features.h"

#include <algorithm>
#include <cmath>

namespace clearroute::panorama {
namespace {

using P = std::array<double, 2>;

double segmentDistance(const P& p, const P& a, const P& b) {
  const double dx = b[0] - a[0], dy = b[1] - a[1];
  const double len2 = dx * dx + dy * dy;
  double t = len2 > 0 ? ((p[0] - a[0]) * dx + (p[1] - a[1]) * dy) / len2 : 0;
  t = std::clamp(t, 0.0, 1.0);
  return std::hypot(p[0] - (a[0] + t * dx), p[1] - (a[1] + t * dy));
}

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
  std::vector<float> f(static_cast<std::size_t>(std::max(nx, 0)) * static_cast<std::size_t>(std::max(ny, 0)), 0.0f);
  if (nx <= 0 || ny <= 0 || !(falloffCells > 0)) return f;
  for (const GridFeature& feature : features) {
    const double w = std::clamp(feature.weight, 0.0, 1.0);
    for (std::size_t k = 0; k + 1 < feature.ij.size(); ++k) {
      const P& a = feature.ij[k];
      const P& b = feature.ij[k + 1];
      // Only the vertices within the falloff of the segment's bounding box can change.
      const int i0 = std::max(0, static_cast<int>(std::floor(std::min(a[0], b[0]) - falloffCells)));
      const int i1 = std::min(nx - 1, static_cast<int>(std::ceil(std::max(a[0], b[0]) + falloffCells)));
      const int j0 = std::max(0, static_cast<int>(std::floor(std::min(a[1], b[1]) - falloffCells)));
      const int j1 = std::min(ny - 1, static_cast<int>(std::ceil(std::max(a[1], b[1]) + falloffCells)));
      for (int j = j0; j <= j1; ++j)
        for (int i = i0; i <= i1; ++i) {
          const double d = segmentDistance({double(i), double(j)}, a, b);
          if (d >= falloffCells) continue;
          const auto value = static_cast<float>(w * (1 - d / falloffCells));
          float& cell = f[static_cast<std::size_t>(j) * static_cast<std::size_t>(nx) + static_cast<std::size_t>(i)];
          cell = std::max(cell, value);
        }
    }
  }
  return f;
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
