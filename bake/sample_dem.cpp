#include "coordinate_transform.h"
#include "sample_dem.h"

#include "bake_error.h"

#include <gdal_priv.h>
#include <ogr_spatialref.h>

#include <algorithm>
#include <cmath>
#include <limits>

namespace clearroute::bake {
namespace {

constexpr const char* kStage = "sample_dem";

}  // namespace

bool bilinear(const double* posts, int width, int height, double fx, double fy, const DemSource& dem,
              double& out) {
  if (!(fx >= 0.0 && fy >= 0.0 && fx <= width - 1 && fy <= height - 1)) return false;
  // At the last row or column the upper neighbour is not needed; step back so both exist.
  int c = std::min(static_cast<int>(std::floor(fx)), std::max(0, width - 2));
  int r = std::min(static_cast<int>(std::floor(fy)), std::max(0, height - 2));
  const double tx = fx - c, ty = fy - r;
  const int c1 = std::min(c + 1, width - 1), r1 = std::min(r + 1, height - 1);
  const double p00 = posts[static_cast<std::size_t>(r) * width + c];
  const double p10 = posts[static_cast<std::size_t>(r) * width + c1];
  const double p01 = posts[static_cast<std::size_t>(r1) * width + c];
  const double p11 = posts[static_cast<std::size_t>(r1) * width + c1];
  if (isVoid(dem, p00) || isVoid(dem, p10) || isVoid(dem, p01) || isVoid(dem, p11)) return false;
  const double raw = (p00 * (1 - tx) + p10 * tx) * (1 - ty) + (p01 * (1 - tx) + p11 * tx) * ty;
  out = (raw * dem.scale + dem.offset) * dem.unitToMetre;
  return true;
}

struct DemSampler::Impl {
  const DemSource& dem;
  const GridPlan& plan;
  GDALDataset* dataset = nullptr;
  TransformPtr toSource;  // null when the same CRS
  TransformPtr toGeo;
  bool sourceIsGeo = false;
  std::vector<double> posts;

  Impl(const DemSource& d, const GridPlan& p) : dem(d), plan(p) {
    dataset = GDALDataset::Open(dem.openName.c_str(), GDAL_OF_RASTER | GDAL_OF_READONLY);
    if (dataset == nullptr) throw BakeError(ExitCode::NotARaster, kStage, dem.displayName, CPLGetLastErrorMsg());
    OGRSpatialReference source, target, geo;
    source.importFromWkt(dem.srsWkt.c_str());
    target.importFromWkt(plan.crsWkt.c_str());
    geo.importFromEPSG(4326);
    for (auto* s : {&source, &target, &geo}) s->SetAxisMappingStrategy(OAMS_TRADITIONAL_GIS_ORDER);
    toGeo.reset(OGRCreateCoordinateTransformation(&target, &geo));
    sourceIsGeo = source.IsSame(&geo);
    if (!source.IsSame(&target) && !sourceIsGeo) toSource.reset(OGRCreateCoordinateTransformation(&target, &source));
    if (!toGeo || (!sourceIsGeo && !source.IsSame(&target) && !toSource))
      throw BakeError(ExitCode::Internal, kStage, dem.displayName, "cannot create coordinate transformations");
  }
  ~Impl() { GDALClose(dataset); }

  // Per-call scratch, kept between calls so that steady-state windows allocate nothing.
  std::vector<double> sx, sy, gx, gy;
  std::vector<int> ok, okGeo, okSource;

  void sample(const VertexRange& range, const VertexRange& geographic, VertexWindow& w) {
    w.range = range;
    const std::size_t n = static_cast<std::size_t>(range.width()) * static_cast<std::size_t>(range.height());
    constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
    w.heightM.assign(n, 0.0);
    w.state.assign(n, 0);
    w.lonDeg.assign(n, kNaN);
    w.latDeg.assign(n, kNaN);
    sx.resize(n);
    sy.resize(n);
    ok.assign(n, 1);
    for (int j = range.j0; j <= range.j1; ++j)
      for (int i = range.i0; i <= range.i1; ++i) {
        const std::size_t k = w.index(i, j);
        sx[k] = i * plan.spacingM;  // the grid is anchored to the CRS origin
        sy[k] = j * plan.spacingM;
      }
    if (sourceIsGeo) {
      // The DEM's own coordinates are the WGS84 positions: every vertex needs them.
      toGeo->Transform(static_cast<int>(n), sx.data(), sy.data(), nullptr, ok.data());
      std::copy(sx.begin(), sx.end(), w.lonDeg.begin());
      std::copy(sy.begin(), sy.end(), w.latDeg.begin());
    } else {
      // WGS84 positions only where asked; then the DEM's coordinates (none to compute when the
      // DEM is in the grid's CRS).
      const VertexRange g{std::max(range.i0, geographic.i0), std::max(range.j0, geographic.j0),
                          std::min(range.i1, geographic.i1), std::min(range.j1, geographic.j1)};
      if (!g.empty()) {
        const std::size_t m = static_cast<std::size_t>(g.width()) * static_cast<std::size_t>(g.height());
        gx.resize(m);
        gy.resize(m);
        okGeo.assign(m, 0);
        std::size_t q = 0;
        for (int j = g.j0; j <= g.j1; ++j)
          for (int i = g.i0; i <= g.i1; ++i, ++q) {
            gx[q] = sx[w.index(i, j)];
            gy[q] = sy[w.index(i, j)];
          }
        toGeo->Transform(static_cast<int>(m), gx.data(), gy.data(), nullptr, okGeo.data());
        q = 0;
        for (int j = g.j0; j <= g.j1; ++j)
          for (int i = g.i0; i <= g.i1; ++i, ++q) {
            const std::size_t k = w.index(i, j);
            w.lonDeg[k] = gx[q];
            w.latDeg[k] = gy[q];
            if (!okGeo[q]) ok[k] = 0;
          }
      }
      if (toSource) {
        okSource.assign(n, 0);
        toSource->Transform(static_cast<int>(n), sx.data(), sy.data(), nullptr, okSource.data());
        for (std::size_t k = 0; k < n; ++k) ok[k] = ok[k] && okSource[k];
      }
    }

    // Fractional post coordinates: post (c, r) is the centre of pixel (c, r).
    const auto& gt = dem.geoTransform;
    double fx0 = 1e300, fx1 = -1e300, fy0 = 1e300, fy1 = -1e300;
    for (std::size_t k = 0; k < n; ++k) {
      sx[k] = (sx[k] - gt[0]) / gt[1] - 0.5;
      sy[k] = (sy[k] - gt[3]) / gt[5] - 0.5;
      fx0 = std::min(fx0, sx[k]);
      fx1 = std::max(fx1, sx[k]);
      fy0 = std::min(fy0, sy[k]);
      fy1 = std::max(fy1, sy[k]);
    }
    const int c0 = std::max(0, static_cast<int>(std::floor(fx0)) - 1);
    const int r0 = std::max(0, static_cast<int>(std::floor(fy0)) - 1);
    const int c1 = std::min(dem.width - 1, static_cast<int>(std::ceil(fx1)) + 1);
    const int r1 = std::min(dem.height - 1, static_cast<int>(std::ceil(fy1)) + 1);
    if (c1 < c0 || r1 < r0) return;  // entirely outside the DEM: all invalid
    const int pw = c1 - c0 + 1, ph = r1 - r0 + 1;
    posts.resize(static_cast<std::size_t>(pw) * static_cast<std::size_t>(ph));
    GDALRasterBand* band = dataset->GetRasterBand(1);
    if (band->RasterIO(GF_Read, c0, r0, pw, ph, posts.data(), pw, ph, GDT_Float64, 0, 0) != CE_None)
      throw BakeError(ExitCode::NotARaster, kStage, dem.displayName, std::string("read failed: ") + CPLGetLastErrorMsg());
    // Posts outside this window are outside the raster too (the window was clipped only there),
    // so a vertex whose four posts are not all in the window is invalid, as it would be anywhere.
    for (std::size_t k = 0; k < n; ++k) {
      if (!ok[k]) continue;
      double h = 0;
      if (bilinear(posts.data(), pw, ph, sx[k] - c0, sy[k] - r0, dem, h)) {
        w.heightM[k] = h;
        w.state[k] = 1;
      }
    }
  }
};

DemSampler::DemSampler(const DemSource& dem, const GridPlan& plan) : impl_(std::make_unique<Impl>(dem, plan)) {}
DemSampler::~DemSampler() = default;
VertexWindow DemSampler::sample(const VertexRange& range) {
  VertexWindow w;
  impl_->sample(range, range, w);
  return w;
}
void DemSampler::sample(const VertexRange& range, const VertexRange& geographic, VertexWindow& out) {
  impl_->sample(range, geographic, out);
}

}  // namespace clearroute::bake
