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

int regionLevel(int nx, int ny, int maxVertices, int levels) {
  int level = 0;
  while (level + 1 < levels && (std::max(nx, ny) >> (level + 1)) >= maxVertices) ++level;
  return level;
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

  // In level-0 vertex indices of the tileset's grid, then the level's.
  const auto centre = georef.value->geodeticToGrid(request.centreLatDeg, request.centreLonDeg);
  const int level = request.level >= 0 ? std::min(request.level, ts.levels - 1)
                                       : regionLevel(request.nx, request.ny, request.maxVertices, ts.levels);
  const auto range = levelGridRange(ts, level);
  const double scale = std::ldexp(1.0, -level);
  const double ci = centre[0] * scale, cj = centre[1] * scale;
  if (!(ci >= range[0] && ci <= range[2] && cj >= range[1] && cj <= range[3]))
    return R::failure(dir.string() + ": the region centre (the look-at point unless --region-centre) " + latLonText(request.centreLatDeg, request.centreLonDeg) +
                      " is outside the tileset's terrain");
  const int gx = range[2] - range[0] + 1, gy = range[3] - range[1] + 1;
  ExtractedRegion out;
  Region& region = out.region;
  const int wantX = (request.nx + (1 << level) - 1) >> level, wantY = (request.ny + (1 << level) - 1) >> level;
  region.nx = std::min(wantX, gx);
  region.ny = std::min(wantY, gy);
  if (level > 0)
    out.warnings.push_back("a region of " + std::to_string(request.nx) + " x " + std::to_string(request.ny) +
                           " vertices is taken from level " + std::to_string(level) + " of the pyramid: " +
                           std::to_string(wantX) + " x " + std::to_string(wantY) + " vertices of " +
                           std::to_string(std::ldexp(ts.gridSpacingM, level)) + " m");
  if (region.nx < wantX || region.ny < wantY)
    out.warnings.push_back("the tileset is smaller than the requested region: using " + std::to_string(region.nx) +
                           " x " + std::to_string(region.ny) + " vertices");
  region.spacingM = std::ldexp(ts.gridSpacingM, level);
  const GridWindow window = centredWindow(ci, cj, region.nx, region.ny, range, level);
  // The region's indices count from the level's first vertex with terrain (ExtractedRegion).
  region.i0 = window.i0 - range[0];
  region.j0 = window.j0 - range[1];

  // Tile x holds vertices [x, x + 1] * cells, so vertex i lies in tile floor((i - 1) / cells) for
  // the east end and floor(i / cells) for the west end of the window.
  std::vector<TileAddress> wanted;
  const int cells = ts.tileCells;
  auto floorDiv = [](int a, int b) { return a / b - ((a % b != 0) && ((a < 0) != (b < 0))); };
  for (int ty = floorDiv(window.j0, cells); ty <= floorDiv(window.j0 + window.ny - 2, cells); ++ty)
    for (int tx = floorDiv(window.i0, cells); tx <= floorDiv(window.i0 + window.nx - 2, cells); ++tx)
      wanted.push_back({tx, ty, level});
  const TileRequestResult got = stream.acquire(wanted);
  if (!got.missing.empty() || got.errors.hasErrors())
    return R::failure(dir.string() + ": tiles of the region cannot be read: " + got.errors.joinedErrors());

  // Draco reorders vertices: stitchTerrainGrid finds each one's grid index from its texcoord.
  auto grid = stitchTerrainGrid(got.tiles, ts, window);
  if (!grid.ok()) return R::failure(dir.string() + ": " + grid.errors.joinedErrors());
  std::vector<Image> textures;
  textures.reserve(got.tiles.size());
  for (const auto& tile : got.tiles) {
    auto png = decodePng(tile->texturePng);
    if (!png.ok()) return R::failure(dir.string() + "/" + tileName(tile->address) + ": texture: " + png.errors.joinedErrors());
    textures.push_back(std::move(*png.value));
  }
  std::vector<const Image*> texturePointers;
  for (const Image& t : textures) texturePointers.push_back(&t);
  region.positions = std::move(grid.value->positions);
  region.normals = std::move(grid.value->normals);
  region.texture = stitchTexture(*grid.value, texturePointers);
  region.texcoords = gridTexcoords(region.nx, region.ny);
  region.indices = gridIndices(region.nx, region.ny);
  // Roads are stored at level 0 only: from the level-0 tiles under the region.
  std::vector<TileAddress> detail;
  for (const TileAddress& a : wanted)
    for (int dy = 0; dy < (1 << level); ++dy)
      for (int dx = 0; dx < (1 << level); ++dx) detail.push_back({(a.x << level) + dx, (a.y << level) + dy, 0});
  const TileRequestResult roads = level == 0 ? got : stream.acquire(detail);
  for (const auto& tile : roads.tiles) out.tileRoads.insert(out.tileRoads.end(), tile->roads.begin(), tile->roads.end());
  out.gridVertices = {gx, gy};
  out.level = level;
  out.frame = ts.frame;
  out.crsWkt = ts.crsWkt;
  out.originE = ts.gridOriginM[0] + range[0] * region.spacingM;
  out.originN = ts.gridOriginM[1] + range[1] * region.spacingM;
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
    const GridWindow placed =
        centredWindow(centre[0], centre[1], region.nx, region.ny, {0, 0, plan.verticesX - 1, plan.verticesY - 1});
    region.i0 = placed.i0;
    region.j0 = placed.j0;
    // Region indices count from the data range's first vertex; the bake's are global.
    const bake::VertexRange range{plan.data.i0 + region.i0, plan.data.j0 + region.j0, plan.data.i0 + region.i0 + region.nx - 1,
                                  plan.data.j0 + region.j0 + region.ny - 1};

    // As the bake does per tile: a window with the void-search margin, filled, then the mesh
    // with normals from one vertex beyond the region, and the painted texture.
    bake::DemSampler sampler(dem, plan);
    bake::VertexWindow window = sampler.sample(bake::grownRange(plan, range, settings.voidSearchCells + 1));
    const bake::FillResult fill =
        bake::fillVoids(window.heightM, window.state, window.range.width(), window.range.height(), settings.voidSearchCells);
    if (fill.unfilled > 0)
      out.warnings.push_back(std::to_string(fill.unfilled) + " DEM voids near the region could not be filled");
    const bake::EcefGrid ecef = bake::toEcefGrid(window, bake::grownRange(plan, range, 1));
    // The mesh's normals and shading; positions and normals then in the tileset's ENU frame.
    const bake::TileLattice lattice{plan.frame.toEcef({0, 0, 0}), plan.positionStepM, plan.frame};
    const bake::TileGeometry geometry = bake::buildMesh(window, ecef, range, plan, lattice);
    const std::size_t n = static_cast<std::size_t>(region.nx) * static_cast<std::size_t>(region.ny);
    region.positions.resize(3 * n);
    region.normals.resize(3 * n);
    for (int j = range.j0; j <= range.j1; ++j)
      for (int i = range.i0; i <= range.i1; ++i) {
        const std::size_t v = static_cast<std::size_t>(j - range.j0) * static_cast<std::size_t>(region.nx) +
                              static_cast<std::size_t>(i - range.i0);
        const Enu p = plan.frame.fromEcef(ecef.at(i, j));
        const Enu nrm = plan.frame.rotateFromEcef({geometry.normals[3 * v], geometry.normals[3 * v + 1], geometry.normals[3 * v + 2]});
        const double xyz[6] = {p.e, p.n, p.u, nrm.e, nrm.n, nrm.u};
        for (int k = 0; k < 3; ++k) {
          region.positions[3 * v + k] = static_cast<float>(xyz[k]);
          region.normals[3 * v + k] = static_cast<float>(xyz[3 + k]);
        }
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
