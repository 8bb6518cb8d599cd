// Real data: the Andorra roads (../shared/data/andorra). Both OSM files (PBF and the highway-only
// XML) give the same car network; the topology matches an independent count over the OSM node
// references; the 14 car-road tunnel ways are flagged; and after draping on the SRTM DEM
// (bilinear, tunnels interpolated), writing and reading the routing graph, the shortest routes
// 1-4 of routes.json come within 2 % of their length_km (which are 2D haversine sums: ours are 3D).
#include "build_road_network.h"
#include "read_roads.h"
#include "test_support.h"
#include "write_routing_graph.h"

#include <clearroute/geodesy.h>
#include <clearroute/route.h>
#include <clearroute/routing_graph.h>

#include <gdal_priv.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <ogr_spatialref.h>

#include <cmath>
#include <cstdio>
#include <map>
#include <memory>
#include <set>

using namespace clearroute;
using namespace clearroute::bake;

namespace {

std::filesystem::path dataDir() { return test::sharedDir() / "data/andorra"; }

struct CtDeleter {
  void operator()(OGRCoordinateTransformation* t) const { OGRCoordinateTransformation::DestroyCT(t); }
};
using CtPtr = std::unique_ptr<OGRCoordinateTransformation, CtDeleter>;

OGRSpatialReference srs(int epsg) {
  OGRSpatialReference s;
  s.importFromEPSG(epsg);
  s.SetAxisMappingStrategy(OAMS_TRADITIONAL_GIS_ORDER);
  return s;
}

/// The SRTM tile in memory, sampled bilinearly at post centres (pixel-is-point).
class Hgt {
 public:
  explicit Hgt(const std::filesystem::path& path) {
    GDALAllRegister();
    GDALDataset* ds = GDALDataset::Open(path.c_str(), GDAL_OF_RASTER | GDAL_OF_READONLY);
    if (!ds) throw std::runtime_error("cannot open " + path.string());
    w_ = ds->GetRasterXSize();
    h_ = ds->GetRasterYSize();
    ds->GetGeoTransform(gt_);
    v_.resize(static_cast<std::size_t>(w_) * static_cast<std::size_t>(h_));
    if (ds->GetRasterBand(1)->RasterIO(GF_Read, 0, 0, w_, h_, v_.data(), w_, h_, GDT_Float64, 0, 0) != CE_None)
      throw std::runtime_error("cannot read " + path.string());
    GDALClose(ds);
  }
  /// Bilinear height; voids (-32768) are left out and the other weights renormalised; a point
  /// with four void posts takes the mean of the valid posts in a growing square around it.
  double at(double lon, double lat) const {
    const double fx = (lon - gt_[0]) / gt_[1] - 0.5, fy = (lat - gt_[3]) / gt_[5] - 0.5;
    const int c = static_cast<int>(std::floor(fx)), r = static_cast<int>(std::floor(fy));
    const double tx = fx - c, ty = fy - r;
    double sum = 0, wsum = 0;
    for (int dy = 0; dy <= 1; ++dy)
      for (int dx = 0; dx <= 1; ++dx) {
        const double v = post(c + dx, r + dy);
        if (std::isnan(v)) continue;
        const double w = (dx ? tx : 1 - tx) * (dy ? ty : 1 - ty);
        sum += w * v;
        wsum += w;
      }
    if (wsum > 1e-9) return sum / wsum;
    for (int radius = 1; radius < 50; ++radius) {
      double s = 0;
      int n = 0;
      for (int y = r - radius; y <= r + radius; ++y)
        for (int x = c - radius; x <= c + radius; ++x)
          if (const double v = post(x, y); !std::isnan(v)) {
            s += v;
            ++n;
          }
      if (n > 0) return s / n;
    }
    return std::nan("");
  }

 private:
  double post(int c, int r) const {
    if (c < 0 || r < 0 || c >= w_ || r >= h_) return std::nan("");
    const double v = v_[static_cast<std::size_t>(r) * static_cast<std::size_t>(w_) + static_cast<std::size_t>(c)];
    return v == -32768 ? std::nan("") : v;
  }
  int w_ = 0, h_ = 0;
  double gt_[6] = {};
  std::vector<double> v_;
};

/// A 50 m grid in EPSG:32631 covering lon 1.40..1.82, lat 42.41..42.70.
GridPlan andorraPlan() {
  const OGRSpatialReference geo = srs(4326), utm = srs(32631);
  CtPtr toUtm(OGRCreateCoordinateTransformation(&geo, &utm));
  double e0 = 1e300, e1 = -1e300, n0 = 1e300, n1 = -1e300;
  for (int k = 0; k <= 100; ++k) {
    const double t = k / 100.0;
    double xs[4] = {1.40, 1.82, 1.40 + 0.42 * t, 1.40 + 0.42 * t};
    double ys[4] = {42.41 + 0.29 * t, 42.41 + 0.29 * t, 42.41, 42.70};
    toUtm->Transform(4, xs, ys);
    for (int m = 0; m < 4; ++m) {
      e0 = std::min(e0, xs[m]);
      e1 = std::max(e1, xs[m]);
      n0 = std::min(n0, ys[m]);
      n1 = std::max(n1, ys[m]);
    }
  }
  GridPlan plan;
  plan.crsName = "EPSG:32631";
  char* wkt = nullptr;
  const char* options[] = {"FORMAT=WKT2_2019", nullptr};
  utm.exportToWkt(&wkt, options);
  plan.crsWkt = wkt;
  CPLFree(wkt);
  plan.spacingM = 50;
  plan.originE = std::floor(e0 / 50) * 50;
  plan.originN = std::floor(n0 / 50) * 50;
  plan.verticesX = static_cast<int>(std::ceil((e1 - plan.originE) / 50)) + 1;
  plan.verticesY = static_cast<int>(std::ceil((n1 - plan.originN) / 50)) + 1;
  plan.tileCells = 256;
  CtPtr toGeo(OGRCreateCoordinateTransformation(&utm, &geo));
  double cx = plan.originE + 0.5 * (plan.verticesX - 1) * 50, cy = plan.originN + 0.5 * (plan.verticesY - 1) * 50;
  toGeo->Transform(1, &cx, &cy);
  plan.frame = LocalFrame(Geodetic{cy, cx, 0});
  return plan;
}

/// Degrees counted independently from the node references of the kept ways (consecutive repeats
/// skipped, as the reader does): interior use 2, way end 1.
std::map<std::int64_t, int> osmDegrees(const RoadSet& set) {
  std::map<std::int64_t, int> degree;
  for (const auto& w : set.ways) {
    std::vector<std::int64_t> ids;
    for (auto k : w.nodes)
      if (ids.empty() || ids.back() != set.nodes[k].id) ids.push_back(set.nodes[k].id);
    for (std::size_t k = 0; k < ids.size(); ++k) degree[ids[k]] += (k == 0 || k + 1 == ids.size()) ? 1 : 2;
  }
  return degree;
}

/// Way id -> node id list, for comparing the two inputs.
std::map<std::int64_t, std::vector<std::int64_t>> wayNodes(const RoadSet& set) {
  std::map<std::int64_t, std::vector<std::int64_t>> out;
  for (const auto& w : set.ways)
    for (auto k : w.nodes) out[w.id].push_back(set.nodes[k].id);
  return out;
}

}  // namespace

TEST(RoadsAndorra, PbfAndXmlGiveTheSameNetworkAndRoutesMatch) {
  const auto pbf = dataDir() / "andorra.osm.pbf";
  const auto xml = dataDir() / "andorra-highways.osm";
  const auto hgt = dataDir() / "N42E001.hgt";
  const auto routesJson = dataDir() / "routes.json";
  CLEARROUTE_REQUIRE_DATA(pbf);
  CLEARROUTE_REQUIRE_DATA(xml);
  CLEARROUTE_REQUIRE_DATA(hgt);
  CLEARROUTE_REQUIRE_DATA(routesJson);
  GDALAllRegister();

  const RoadSet fromPbf = readRoads(pbf);
  const RoadSet fromXml = readRoads(xml);
  EXPECT_EQ(fromPbf.ways.size(), 1174u);  // README: 1,174 car-type ways
  EXPECT_EQ(fromPbf.ways.size(), fromXml.ways.size());
  EXPECT_EQ(fromPbf.nodes.size(), fromXml.nodes.size());
  EXPECT_EQ(fromPbf.stats.nodeRefsMissing, 0);
  EXPECT_EQ(fromXml.stats.nodeRefsMissing, 0);
  EXPECT_TRUE(wayNodes(fromPbf) == wayNodes(fromXml));
  {
    std::map<std::int64_t, std::pair<double, double>> a;
    for (const auto& n : fromPbf.nodes) a[n.id] = {n.lonDeg, n.latDeg};
    std::size_t same = 0;
    for (const auto& n : fromXml.nodes) same += a.count(n.id) && a[n.id] == std::make_pair(n.lonDeg, n.latDeg);
    EXPECT_EQ(same, fromXml.nodes.size());
  }
  std::set<std::int64_t> tunnelWays;
  for (const auto& w : fromPbf.ways)
    if (w.tunnel) tunnelWays.insert(w.id);
  EXPECT_EQ(tunnelWays.size(), 14u);
  EXPECT_TRUE(tunnelWays.count(6176755));  // Túnel d'Envalira

  const GridPlan plan = andorraPlan();
  RoadNetwork net = buildRoadNetwork(fromPbf, plan);
  const RoadNetwork netXml = buildRoadNetwork(fromXml, plan);
  EXPECT_EQ(net.counts.nodes, netXml.counts.nodes);
  EXPECT_EQ(net.counts.edges, netXml.counts.edges);
  EXPECT_EQ(net.counts.junctions, netXml.counts.junctions);
  EXPECT_EQ(net.counts.waysClipped, 0);
  EXPECT_EQ(net.counts.boundaryPoints, 0);
  EXPECT_NEAR(net.counts.kmKept, 413.7, 413.7 * 0.005);  // README: 413.7 km (haversine); UTM k ~ 0.9996

  // Topology against the independent count.
  const auto degree = osmDegrees(fromPbf);
  std::int64_t junctions = 0, deadEnds = 0;
  for (const auto& [id, d] : degree) {
    junctions += d >= 3;
    deadEnds += d == 1;
  }
  EXPECT_EQ(net.counts.junctions, junctions);
  EXPECT_EQ(net.counts.deadEnds, deadEnds);
  for (const auto& n : net.nodes) ASSERT_EQ(n.degree, degree.at(n.id)) << "node " << n.id;
  std::printf("[andorra] %zu ways, %zu nodes; network: %lld nodes (%lld junctions, %lld dead ends, %lld joints), "
              "%lld edges (%lld oneway, %lld tunnel), %.1f km\n",
              fromPbf.ways.size(), fromPbf.nodes.size(), static_cast<long long>(net.counts.nodes),
              static_cast<long long>(net.counts.junctions), static_cast<long long>(net.counts.deadEnds),
              static_cast<long long>(net.counts.joints), static_cast<long long>(net.counts.edges),
              static_cast<long long>(net.counts.onewayEdges), static_cast<long long>(net.counts.tunnelEdges),
              net.counts.kmKept);

  // Drape on the DEM, then tunnels.
  const Hgt dem(hgt);
  const OGRSpatialReference geo = srs(4326), utm = srs(32631);
  CtPtr toGeo(OGRCreateCoordinateTransformation(&utm, &geo));
  auto geoOf = [&](double e, double n) {
    double x = e, y = n;
    toGeo->Transform(1, &x, &y);
    return std::make_pair(x, y);
  };
  EXPECT_EQ(drapeRoadNetwork(net,
                             [&](double e, double n) {
                               const auto [lon, lat] = geoOf(e, n);
                               return dem.at(lon, lat);
                             }),
            0);
  RoadNetwork draped = net;
  interpolateTunnelHeights(net);
  double maxCover = 0;  // how far the DEM surface lies above the Envalira tunnel
  for (std::size_t k = 0; k < net.edges.size(); ++k) {
    const auto& e = net.edges[k];
    if (!e.tunnel) {
      for (std::size_t p = 0; p < e.points.size(); ++p) ASSERT_EQ(e.points[p].heightM, draped.edges[k].points[p].heightM);
      continue;
    }
    const double lo = std::min(net.nodes[e.from].heightM, net.nodes[e.to].heightM);
    const double hi = std::max(net.nodes[e.from].heightM, net.nodes[e.to].heightM);
    for (std::size_t p = 0; p < e.points.size(); ++p) {
      EXPECT_GE(e.points[p].heightM, lo - 1e-6);
      EXPECT_LE(e.points[p].heightM, hi + 1e-6);
      if (e.wayId == 6176755) maxCover = std::max(maxCover, draped.edges[k].points[p].heightM - e.points[p].heightM);
    }
  }
  std::printf("[andorra] Envalira tunnel: the DEM lies up to %.0f m above the interpolated road\n", maxCover);
  EXPECT_GT(maxCover, 100.0);

  // Write, read back, route.
  const auto dir = test::scratchDir("roads_andorra");
  auto toEnu = [&](double e, double n, double h) {
    const auto [lon, lat] = geoOf(e, n);
    return plan.frame.toEnu(Geodetic{lat, lon, h});
  };
  const RoutingGraphReport report = writeRoutingGraph(dir / kRoutingGraphFileName, net, toEnu, plan.frame.origin());
  EXPECT_EQ(report.undrapedPoints, 0);
  auto parsed = parseRoutingGraph(test::readBytes(dir / kRoutingGraphFileName));
  ASSERT_TRUE(parsed.ok()) << parsed.errors.joinedErrors();
  const RoutingGraph& g = *parsed.value;
  std::printf("[andorra] routing_graph.bin: %llu bytes, %zu nodes, %zu directed edges, %zu points\n",
              static_cast<unsigned long long>(report.bytes), g.nodes.size(), g.edges.size(), g.points.size());
  EXPECT_EQ(g.nodes.size(), net.nodes.size());
  std::set<std::int64_t> graphTunnelWays;
  for (const auto& e : g.edges)
    if (e.tunnel()) graphTunnelWays.insert(e.wayId);
  EXPECT_EQ(graphTunnelWays, tunnelWays);
  std::int64_t graphJunctions = 0;
  for (const auto& n : g.nodes) graphJunctions += n.kind == NodeKind::Junction;
  EXPECT_EQ(graphJunctions, junctions);

  std::map<std::int64_t, std::pair<double, double>> lonLat;
  for (const auto& nd : fromPbf.nodes) lonLat[nd.id] = {nd.lonDeg, nd.latDeg};
  const auto routes = nlohmann::json::parse(test::readText(routesJson))["routes"];
  ASSERT_GE(routes.size(), 4u);
  for (std::size_t k = 0; k < 4; ++k) {
    const auto& r = routes[k];
    const std::int64_t from = r["start"]["node"].get<std::int64_t>(), to = r["end"]["node"].get<std::int64_t>();
    const double expectedKm = r["length_km"].get<double>();
    // A route end may be a degree-2 OSM node inside an edge: findRoute handles both.
    auto route = findRoute(g, from, to);
    ASSERT_TRUE(route.ok()) << r["name"] << ": " << route.errors.joinedErrors();
    double tunnelM = 0;
    for (std::size_t p = 1; p < route.value->points.size(); ++p)
      if (route.value->tunnel[p] && route.value->tunnel[p - 1]) tunnelM += route.value->distanceM[p] - route.value->distanceM[p - 1];
    const double km = route.value->lengthM / 1000.0;
    // The same path measured like routes.json: haversine on a sphere of 6371.0088 km.
    double haversineKm = 0;
    for (std::size_t p = 1; p < route.value->pointIds.size(); ++p) {
      const auto [lon0, lat0] = lonLat.at(route.value->pointIds[p - 1]);
      const auto [lon1, lat1] = lonLat.at(route.value->pointIds[p]);
      const double rad = 3.14159265358979323846 / 180.0;
      const double a = std::pow(std::sin((lat1 - lat0) * rad / 2), 2) +
                       std::cos(lat0 * rad) * std::cos(lat1 * rad) * std::pow(std::sin((lon1 - lon0) * rad / 2), 2);
      haversineKm += 2 * 6371.0088 * std::asin(std::sqrt(a));
    }
    std::printf("[andorra] route %zu %s: %.3f km 3D (routes.json %.2f km, %+.2f %%; this path 2D haversine %.3f km), "
                "%zu points (json %d nodes), tunnel %.0f m\n",
                k + 1, r["name"].get<std::string>().c_str(), km, expectedKm, 100.0 * (km - expectedKm) / expectedKm,
                haversineKm, route.value->points.size(), r["shortest_path_nodes"].get<int>(), tunnelM);
    EXPECT_NEAR(km, expectedKm, 0.02 * expectedKm) << r["name"];
    // routes.json's path is the 2D-shortest (rounded to 10 m); ours is 3D-shortest, so in 2D it is
    // no shorter, and only a little longer where a flatter detour wins.
    EXPECT_GE(haversineKm, expectedKm - 0.006) << r["name"];
    EXPECT_LE(haversineKm, expectedKm * 1.005) << r["name"];
    EXPECT_EQ(tunnelM, 0.0);  // README: none of the four routes goes through a tunnel
  }
}

TEST(RoadsAndorra, TruncatedPbfIsUnreadable) {
  const auto pbf = dataDir() / "andorra.osm.pbf";
  CLEARROUTE_REQUIRE_DATA(pbf);
  auto bytes = test::readBytes(pbf);
  bytes.resize(bytes.size() / 2);
  const auto dir = test::scratchDir("roads_andorra_truncated");
  {
    std::FILE* f = std::fopen((dir / "half.osm.pbf").c_str(), "wb");
    ASSERT_NE(f, nullptr);
    std::fwrite(bytes.data(), 1, bytes.size(), f);
    std::fclose(f);
  }
  const RoadReadOutcome out = tryReadRoads(dir / "half.osm.pbf");
  ASSERT_TRUE(out.error.has_value());
  EXPECT_EQ(out.error->code(), ExitCode::RoadsUnreadable);
}
