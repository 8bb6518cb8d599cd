// The panorama's terrain region: stitched from baked tiles, or sampled from a DEM with the bake's
// stages, plus the grid georeference that places features on it.
#include "panorama_region.h"

#include "bake.h"
#include "bake_error.h"
#include "build_mesh.h"
#include "fill_voids.h"
#include "open_dem.h"
#include "paint_texture.h"
#include "plan_grid.h"
#include "sample_dem.h"

#include <clearroute/fetch.h>
#include <gdal_priv.h>
#include <clearroute/tile_cache.h>

#include <algorithm>
#include <cmath>

namespace clearroute::panorama {
namespace {

// The region's own uv: texel centres of an nx x ny image, row 0 north (v down), like the tiles.
std::vector<float> gridTexcoords(int nx, int ny) {
  std::vector<float> uv(2 * static_cast<std::size_t>(nx) * static_cast<std::size_t>(ny));
  for (int j = 0; j < ny; ++j)
    for (int i = 0; i < nx; ++i) {
      const std::size_t v = static_cast<std::size_t>(j) * static_cast<std::size_t>(nx) + static_cast<std::size_t>(i);
      uv[2 * v] = static_cast<float>((i + 0.5) / nx);
      uv[2 * v + 1] = static_cast<float>((ny - 1 - j + 0.5) / ny);
    }
  return uv;
}

// First region vertex of a span of `n` vertices centred on grid coordinate `centre`, kept
// inside a grid of `total` vertices.
int placeRange(double centre, int n, int total) {
  return std::clamp(static_cast<int>(std::lround(centre)) - n / 2, 0, total - n);
}

std::string latLonText(double lat, double lon) {
  char text[64];
  std::snprintf(text, sizeof text, "%.6f,%.6f", lat, lon);
  return text;
}

}  // namespace

Result<GridGeoref> GridGeoref::make(const LocalFrame& frame, const std::string& crsWkt, double originE, double originN,
                                    double spacingM) {
  OGRSpatialReference geo, target;
  geo.importFromEPSG(4326);
  if (target.SetFromUserInput(crsWkt.c_str()) != OGRERR_NONE)
    return Result<GridGeoref>::failure("the grid CRS is not a valid CRS definition");
  geo.SetAxisMappingStrategy(OAMS_TRADITIONAL_GIS_ORDER);  // x = lon, y = lat, as the bake
  target.SetAxisMappingStrategy(OAMS_TRADITIONAL_GIS_ORDER);
  bake::TransformPtr ct(OGRCreateCoordinateTransformation(&geo, &target));
  if (!ct) return Result<GridGeoref>::failure("cannot transform WGS84 into the grid CRS");
  Result<GridGeoref> r;
  r.value.emplace();
  r.value->frame_ = frame;
  r.value->toCrs_ = std::move(ct);
  r.value->originE_ = originE;
  r.value->originN_ = originN;
  r.value->spacingM_ = spacingM;
  return r;
}

std::array<double, 2> GridGeoref::geodeticToGrid(double latDeg, double lonDeg) const {
  double x = lonDeg, y = latDeg;
  int ok = 0;
  if (!toCrs_->Transform(1, &x, &y, nullptr, &ok) || !ok) return {NAN, NAN};
  return {(x - originE_) / spacingM_, (y - originN_) / spacingM_};
}

std::array<double, 2> GridGeoref::enuToGrid(const Enu& p) const {
  const Geodetic g = frame_.toGeodetic(p);
  return geodeticToGrid(g.latDeg, g.lonDeg);
}

std::vector<std::uint32_t> gridIndices(int nx, int ny) {
  std::vector<std::uint32_t> idx;
  idx.reserve(6 * static_cast<std::size_t>(std::max(nx - 1, 0)) * static_cast<std::size_t>(std::max(ny - 1, 0)));
  const auto w = static_cast<std::uint32_t>(nx);
  for (std::uint32_t j = 0; j + 1 < static_cast<std::uint32_t>(ny); ++j)
    for (std::uint32_t i = 0; i + 1 < w; ++i) {
      const std::uint32_t a = j * w + i, b = a + 1, c = a + w + 1, d = a + w;
      idx.insert(idx.end(), {a, b, c, a, c, d});
    }
  return idx;
}

SurfacePoint surfacePoint(std::span<const float> positions, int nx, int ny, double fi, double fj) {
  fi = std::clamp(fi, 0.0, double(nx - 1));
  fj = std::clamp(fj, 0.0, double(ny - 1));
  const int ci = std::min(static_cast<int>(fi), nx - 2), cj = std::min(static_cast<int>(fj), ny - 2);
  const double s = fi - ci, t = fj - cj;
  auto at = [&](int i, int j) {
    const std::size_t v = 3 * (static_cast<std::size_t>(j) * static_cast<std::size_t>(nx) + static_cast<std::size_t>(i));
    return std::array<double, 3>{positions[v], positions[v + 1], positions[v + 2]};
  };
  const auto a = at(ci, cj), b = at(ci + 1, cj), c = at(ci + 1, cj + 1), d = at(ci, cj + 1);
  std::array<double, 3> p{}, e1{}, e2{};
  for (int k = 0; k < 3; ++k) {
    if (s >= t) {  // triangle (a, b, c)
      p[k] = (1 - s) * a[k] + (s - t) * b[k] + t * c[k];
      e1[k] = b[k] - a[k];
      e2[k] = c[k] - a[k];
    } else {  // triangle (a, c, d)
      p[k] = (1 - t) * a[k] + s * c[k] + (t - s) * d[k];
      e1[k] = c[k] - a[k];
      e2[k] = d[k] - a[k];
    }
  }
  std::array<double, 3> n{e1[1] * e2[2] - e1[2] * e2[1], e1[2] * e2[0] - e1[0] * e2[2], e1[0] * e2[1] - e1[1] * e2[0]};
  const double len = std::sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
  if (len > 0)
    for (double& x : n) x /= len;
  return {{p[0], p[1], p[2]}, n};
}

std::vector<GridFeature> toRegionGrid(std::span<const GeoFeature> features, const GridGeoref& georef,
                                      const Region& region) {
  std::vector<GridFeature> grid;
  for (const GeoFeature& f : features) {
    GridFeature g{f.kind, f.weight, f.name, {}};
    for (const auto& p : f.lonLat) {
      const auto ij = georef.geodeticToGrid(p[1], p[0]);
      if (std::isfinite(ij[0]) && std::isfinite(ij[1])) g.ij.push_back({ij[0] - region.i0, ij[1] - region.j0});
    }
    if (g.ij.size() >= 2) grid.push_back(std::move(g));
  }
  return clipToGrid(grid, region.nx, region.ny);
}

Result<ExtractedRegion> extractRegionFromTiles(const std::filesystem::path& dir, const RegionRequest& request) {
  using R = Result<ExtractedRegion>;
  TileCacheOptions cache;
  cache.synchronous = true;                   // every tile inline, in order: reproducible
  cache.budgetBytes = std::size_t{2} << 30;   // the region's tiles must all stay decoded together
  auto opened = TileStream::open(std::make_unique<FileFetcher>(dir), cache);
  if (!opened.ok()) return R::failure(dir.string() + ": " + opened.errors.joinedErrors());
  TileStream& stream = **opened.value;
  const TilesetInfo& ts = stream.tileset();
  auto georef = GridGeoref::make(ts.frame, ts.crsWkt, ts.gridOriginM[0], ts.gridOriginM[1], ts.gridSpacingM);
  if (!georef.ok()) return R::failure(dir.string() + "/tileset.json: " + georef.errors.joinedErrors());

  const auto centre = georef.value->geodeticToGrid(request.centreLatDeg, request.centreLonDeg);
  const int gx = ts.gridVertices[0], gy = ts.gridVertices[1];
  if (!(centre[0] >= 0 && centre[0] <= gx - 1 && centre[1] >= 0 && centre[1] <= gy - 1))
    return R::failure(dir.string() + ": the region centre (the look-at point unless --region-centre) " + latLonText(request.centreLatDeg, request.centreLonDeg) +
                      " is outside the tileset's terrain");
  ExtractedRegion out;
  Region& region = out.region;
  region.nx = std::min(request.nx, gx);
  region.ny = std::min(request.ny, gy);
  if (region.nx < request.nx || region.ny < request.ny)
    out.warnings.push_back("the tileset is smaller than the requested region: using " + std::to_string(region.nx) +
                           " x " + std::to_string(region.ny) + " vertices");
  region.spacingM = ts.gridSpacingM;
  region.i0 = placeRange(centre[0], region.nx, gx);
  region.j0 = placeRange(centre[1], region.ny, gy);

  std::vector<TileAddress> wanted;
  const int cells = ts.tileCells;
  for (int ty = region.j0 / cells; ty <= std::min(ts.tileCount[1] - 1, (region.j0 + region.ny - 1) / cells); ++ty)
    for (int tx = region.i0 / cells; tx <= std::min(ts.tileCount[0] - 1, (region.i0 + region.nx - 1) / cells); ++tx)
      wanted.push_back({tx, ty});
  const TileRequestResult got = stream.acquire(wanted);
  if (!got.missing.empty() || got.errors.hasErrors())
    return R::failure(dir.string() + ": tiles of the region cannot be read: " + got.errors.joinedErrors());

  const std::size_t n = static_cast<std::size_t>(region.nx) * static_cast<std::size_t>(region.ny);
  region.positions.assign(3 * n, 0.0f);
  region.normals.assign(3 * n, 0.0f);
  region.texture = {region.nx, region.ny, std::vector<std::uint8_t>(3 * n, 0)};
  std::vector<std::uint8_t> filled(n, 0);
  for (const auto& tile : got.tiles) {
    auto png = decodePng(tile->texturePng);
    if (!png.ok()) return R::failure(dir.string() + "/" + tileName(tile->address) + ": texture: " + png.errors.joinedErrors());
    const Image& tex = *png.value;
    for (std::size_t v = 0; v < tile->vertexCount(); ++v) {
      const Enu p{tile->positions[3 * v], tile->positions[3 * v + 1], tile->positions[3 * v + 2]};
      // Draco reorders vertices, so each one finds its grid index from its position.
      const auto ij = georef.value->enuToGrid(p);
      const long gi = std::lround(ij[0]), gj = std::lround(ij[1]);
      if (std::abs(ij[0] - double(gi)) > 0.05 || std::abs(ij[1] - double(gj)) > 0.05) continue;  // not a grid vertex
      const long ri = gi - region.i0, rj = gj - region.j0;
      if (ri < 0 || rj < 0 || ri >= region.nx || rj >= region.ny) continue;
      const std::size_t r = static_cast<std::size_t>(rj) * static_cast<std::size_t>(region.nx) + static_cast<std::size_t>(ri);
      for (int k = 0; k < 3; ++k) {
        region.positions[3 * r + k] = tile->positions[3 * v + k];
        region.normals[3 * r + k] = tile->normals[3 * v + k];
      }
      const int tx = std::clamp(static_cast<int>(tile->texcoords[2 * v] * float(tex.width)), 0, tex.width - 1);
      const int ty = std::clamp(static_cast<int>(tile->texcoords[2 * v + 1] * float(tex.height)), 0, tex.height - 1);
      const std::size_t src = 3 * (static_cast<std::size_t>(ty) * static_cast<std::size_t>(tex.width) + static_cast<std::size_t>(tx));
      const std::size_t dst = 3 * (static_cast<std::size_t>(region.ny - 1 - rj) * static_cast<std::size_t>(region.nx) +
                                   static_cast<std::size_t>(ri));
      std::copy_n(tex.rgb.begin() + static_cast<std::ptrdiff_t>(src), 3, region.texture.rgb.begin() + static_cast<std::ptrdiff_t>(dst));
      filled[r] = 1;
    }
  }
  const auto missing = std::count(filled.begin(), filled.end(), std::uint8_t{0});
  if (missing > 0)
    return R::failure(dir.string() + ": " + std::to_string(missing) + " vertices of the region are in no tile");
  region.texcoords = gridTexcoords(region.nx, region.ny);
  region.indices = gridIndices(region.nx, region.ny);
  for (const auto& tile : got.tiles) out.tileRoads.insert(out.tileRoads.end(), tile->roads.begin(), tile->roads.end());
  out.gridVertices = {gx, gy};
  out.frame = ts.frame;
  out.crsWkt = ts.crsWkt;
  out.originE = ts.gridOriginM[0];
  out.originN = ts.gridOriginM[1];
  R r;
  r.value = std::move(out);
  return r;
}

Result<ExtractedRegion> extractRegionFromDem(const std::filesystem::path& demPath, double gridSpacingM,
                                             const RegionRequest& request) {
  using R = Result<ExtractedRegion>;
  GDALAllRegister();  // as bake.cpp: every driver (SRTMHGT, GTiff, ...) before opening
  try {
    const bake::DemSource dem = bake::openDem({demPath});
    const bake::DemStats stats = bake::scanDem(dem);
    bake::BakeSettings settings;
    settings.demPaths = {demPath};
    settings.gridSpacingM = gridSpacingM;
    const bake::GridPlan plan = bake::planGrid(dem, stats, settings);
    auto georef = GridGeoref::make(plan.frame, plan.crsWkt, plan.originE, plan.originN, plan.spacingM);
    if (!georef.ok()) return R::failure(demPath.string() + ": " + georef.errors.joinedErrors());
    const auto centre = georef.value->geodeticToGrid(request.centreLatDeg, request.centreLonDeg);
    if (!(centre[0] >= 0 && centre[0] <= plan.verticesX - 1 && centre[1] >= 0 && centre[1] <= plan.verticesY - 1))
      return R::failure(demPath.string() + ": the region centre (the look-at point unless --region-centre) " +
                        latLonText(request.centreLatDeg, request.centreLonDeg) + " is outside the DEM");
    ExtractedRegion out;
    Region& region = out.region;
    region.nx = std::min(request.nx, plan.verticesX);
    region.ny = std::min(request.ny, plan.verticesY);
    region.spacingM = plan.spacingM;
    region.i0 = placeRange(centre[0], region.nx, plan.verticesX);
    region.j0 = placeRange(centre[1], region.ny, plan.verticesY);
    const bake::VertexRange range{region.i0, region.j0, region.i0 + region.nx - 1, region.j0 + region.ny - 1};

    // As the bake does per tile: a window with the void-search margin, filled, then the mesh
    // with normals from one vertex beyond the region, and the painted texture.
    bake::DemSampler sampler(dem, plan);
    bake::VertexWindow window = sampler.sample(bake::grownRange(plan, range, settings.voidSearchCells + 1));
    const bake::FillResult fill =
        bake::fillVoids(window.heightM, window.state, window.range.width(), window.range.height(), settings.voidSearchCells);
    if (fill.unfilled > 0)
      out.warnings.push_back(std::to_string(fill.unfilled) + " DEM voids near the region could not be filled");
    const bake::EnuGrid enu = bake::toEnuGrid(window, bake::grownRange(plan, range, 1), plan);
    const bake::TileGeometry geometry = bake::buildMesh(window, enu, range, plan);
    const std::size_t n = static_cast<std::size_t>(region.nx) * static_cast<std::size_t>(region.ny);
    region.positions.resize(3 * n);
    region.normals.resize(3 * n);
    for (std::size_t v = 0; v < n; ++v) {  // glTF (e, u, -n) back to ENU
      region.positions[3 * v] = geometry.positionsGltf[3 * v];
      region.positions[3 * v + 1] = -geometry.positionsGltf[3 * v + 2];
      region.positions[3 * v + 2] = geometry.positionsGltf[3 * v + 1];
      region.normals[3 * v] = geometry.normalsGltf[3 * v];
      region.normals[3 * v + 1] = -geometry.normalsGltf[3 * v + 2];
      region.normals[3 * v + 2] = geometry.normalsGltf[3 * v + 1];
    }
    region.texture = {region.nx, region.ny, bake::paintTexture(geometry.heightM, geometry.normalEnu, region.nx, region.ny)};
    region.texcoords = gridTexcoords(region.nx, region.ny);
    region.indices = gridIndices(region.nx, region.ny);
    out.gridVertices = {plan.verticesX, plan.verticesY};
    out.frame = plan.frame;
    out.crsWkt = plan.crsWkt;
    out.originE = plan.originE;
    out.originN = plan.originN;
    R r;
    r.value = std::move(out);
    return r;
  } catch (const bake::BakeError& e) {
    return R::failure(e.what());
  }
}

}  // namespace clearroute::panorama
