#include "coordinate_transform.h"
#include "input_file.h"
#include "read_roads.h"

#include <gdal_priv.h>
#include <ogr_spatialref.h>
#include <ogrsf_frmts.h>

#include <expat.h>
#include <osmium/handler.hpp>
#include <osmium/io/any_input.hpp>
#include <osmium/visitor.hpp>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <limits>
#include <memory>
#include <numbers>
#include <numeric>
#include <system_error>
#include <unordered_map>
#include <unordered_set>

namespace clearroute::bake {
namespace {

constexpr const char* kStage = "read_roads";

std::string lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return s;
}

bool endsWith(const std::string& s, const std::string& suffix) {
  return s.size() >= suffix.size() && s.compare(s.size() - suffix.size(), suffix.size(), suffix) == 0;
}


/// The way attributes both readers share.
struct WayTags {
  std::string highway, oneway, junction, tunnel, bridge, name, ref, area;
};

/// The kept-class filter: highway in `classes` (when the input has a highway attribute at all)
/// and not area=yes.
bool isKeptRoad(const WayTags& t, bool haveHighway, const std::unordered_set<std::string>& classes) {
  if (haveHighway && classes.count(t.highway) == 0) return false;
  return t.area != "yes";
}

/// The tag rules: class, names, oneway direction, tunnel and bridge.
void setRoadTags(const WayTags& t, RoadWay& way) {
  way.highway = t.highway;
  way.roadClass = roadClassFromHighway(t.highway);
  way.name = t.name;
  way.ref = t.ref;
  const int dir = onewayDirection(t.oneway, t.highway, t.junction);
  way.oneway = dir != 0;
  way.reversed = dir < 0;
  way.tunnel = tagIsTrue(t.tunnel);
  way.bridge = tagIsTrue(t.bridge);
}

/// Removes consecutive repeats; reverses for oneway=-1. False when fewer than 2 nodes remain.
bool finishNodes(RoadWay& way) {
  way.nodes.erase(std::unique(way.nodes.begin(), way.nodes.end()), way.nodes.end());
  if (way.nodes.size() < 2) return false;
  if (way.reversed) std::reverse(way.nodes.begin(), way.nodes.end());
  return true;
}

// ---------------------------------------------------------------------------------------------
// OSM via libosmium: pass 1 keeps the selected ways and collects their node ids, pass 2 reads
// only the locations of those nodes. Shared by the roads below and clearroute-panorama.

struct WayPass : osmium::handler::Handler {
  const OsmWayQuery* query = nullptr;
  std::int64_t waysRead = 0;
  std::int64_t duplicates = 0;                     // selected ways whose id came before
  std::unordered_set<std::int64_t> seen;           // ids of the selected ways
  std::vector<OsmWay> ways;                        // selected, `nodes` still empty
  std::vector<std::vector<std::int64_t>> wayRefs;  // node ids per selected way, as in the file

  void way(const osmium::Way& w) {
    ++waysRead;
    OsmTags tags;
    for (const std::string& key : query->keys)
      if (const char* value = w.tags().get_value_by_key(key.c_str())) tags.emplace(key, value);
    if (!query->select(tags)) return;
    if (!seen.insert(w.id()).second) {
      ++duplicates;
      return;
    }
    std::vector<std::int64_t> refs;
    refs.reserve(w.nodes().size());
    for (const auto& nr : w.nodes()) refs.push_back(nr.ref());
    ways.push_back({w.id(), std::move(tags), {}});
    wayRefs.push_back(std::move(refs));
  }
};

/// The nodes the selected ways use, as the node pass meets them: the first occurrence of an id
/// wins; a later one with other coordinates is counted.
struct NodeTable {
  enum : std::uint8_t { kUnseen = 0, kValid = 1, kInvalid = 2 };
  const std::unordered_map<std::int64_t, std::uint32_t>* index = nullptr;  // node id -> slot
  std::vector<RoadNode> slots;
  std::vector<std::uint8_t> state;
  std::int64_t duplicates = 0;

  void record(std::int64_t id, bool valid, double lonDeg, double latDeg) {
    const auto it = index->find(id);
    if (it == index->end()) return;
    std::uint8_t& st = state[it->second];
    RoadNode& node = slots[it->second];
    if (st != kUnseen) {
      if ((st == kValid) != valid || (valid && (node.lonDeg != lonDeg || node.latDeg != latDeg))) ++duplicates;
      return;
    }
    st = valid ? kValid : kInvalid;
    if (valid) {
      node.lonDeg = lonDeg;
      node.latDeg = latDeg;
    }
  }
  void reset() {
    std::fill(state.begin(), state.end(), kUnseen);
    duplicates = 0;
  }
};

struct NodePass : osmium::handler::Handler {
  NodeTable* table = nullptr;
  void node(const osmium::Node& n) {
    const osmium::Location l = n.location();
    table->record(n.id(), l.valid(), l.valid() ? l.lon_without_check() : 0.0, l.valid() ? l.lat_without_check() : 0.0);
  }
};

/// A coordinate as libosmium keeps it (1e-7 degrees), or NaN when it is not a finite number
/// within +-limit degrees.
double parseCoordinate(const char* text, double limit) {
  char* end = nullptr;
  const double v = std::strtod(text, &end);
  if (end == text || *end != '\0' || !std::isfinite(v) || std::abs(v) > limit) return std::numeric_limits<double>::quiet_NaN();
  return static_cast<double>(std::llround(v * 1e7)) / 1e7;
}

/// The node pass for an OSM XML file whose coordinates libosmium refuses to parse (it stops the
/// whole file at lat="1000" or lat="nan"): every <node> element through expat, decompressed as
/// libosmium would, an unusable coordinate making that node invalid instead of the file.
void readXmlNodesTolerantly(const osmium::io::File& file, NodeTable& table) {
  const int fd = osmium::io::detail::open_for_reading(file.filename());
  const auto decompressor = osmium::io::CompressionFactory::instance().create_decompressor(file.compression(), fd);
  std::unique_ptr<std::remove_pointer_t<XML_Parser>, decltype(&XML_ParserFree)> parser(XML_ParserCreate(nullptr),
                                                                                       &XML_ParserFree);
  XML_SetUserData(parser.get(), &table);
  XML_SetStartElementHandler(parser.get(), [](void* user, const XML_Char* name, const XML_Char** attrs) {
    if (std::strcmp(name, "node") != 0) return;
    const char *id = nullptr, *lat = nullptr, *lon = nullptr;
    for (; *attrs != nullptr; attrs += 2) {
      if (std::strcmp(attrs[0], "id") == 0) id = attrs[1];
      if (std::strcmp(attrs[0], "lat") == 0) lat = attrs[1];
      if (std::strcmp(attrs[0], "lon") == 0) lon = attrs[1];
    }
    if (id == nullptr) return;
    const double la = lat ? parseCoordinate(lat, 90) : std::numeric_limits<double>::quiet_NaN();
    const double lo = lon ? parseCoordinate(lon, 180) : std::numeric_limits<double>::quiet_NaN();
    const bool valid = std::isfinite(la) && std::isfinite(lo);
    static_cast<NodeTable*>(user)->record(std::strtoll(id, nullptr, 10), valid, valid ? lo : 0.0, valid ? la : 0.0);
  });
  for (std::string chunk = decompressor->read(); !chunk.empty(); chunk = decompressor->read())
    if (XML_Parse(parser.get(), chunk.data(), static_cast<int>(chunk.size()), 0) == XML_STATUS_ERROR)
      throw std::runtime_error(std::string("XML error: ") + XML_ErrorString(XML_GetErrorCode(parser.get())));
  if (XML_Parse(parser.get(), nullptr, 0, 1) == XML_STATUS_ERROR)
    throw std::runtime_error(std::string("XML error: ") + XML_ErrorString(XML_GetErrorCode(parser.get())));
  decompressor->close();
}

/// The two passes; libosmium's exceptions pass through.
OsmWaySet readOsmPasses(const std::filesystem::path& path, const OsmWayQuery& query) {
  const osmium::io::File file(path.string());
  WayPass ways;
  ways.query = &query;
  {
    osmium::io::Reader reader(file, osmium::osm_entity_bits::way);
    osmium::apply(reader, ways);
    reader.close();
  }
  // One slot per node in order of first use by the selected ways.
  std::unordered_map<std::int64_t, std::uint32_t> index;
  NodeTable table;
  table.index = &index;
  for (const auto& refs : ways.wayRefs)
    for (std::int64_t id : refs)
      if (index.emplace(id, static_cast<std::uint32_t>(table.slots.size())).second) table.slots.push_back({id, 0, 0});
  table.state.assign(table.slots.size(), NodeTable::kUnseen);
  if (!table.slots.empty()) {
    try {
      NodePass nodes;
      nodes.table = &table;
      osmium::io::Reader reader(file, osmium::osm_entity_bits::node);
      osmium::apply(reader, nodes);
      reader.close();
    } catch (const osmium::invalid_location&) {
      if (file.format() != osmium::io::file_format::xml) throw;
      table.reset();
      readXmlNodesTolerantly(file, table);
    }
  }

  // Only the valid nodes found in the file, order kept; way refs without a node are dropped;
  // ways using a node with an invalid location are dropped whole.
  OsmWaySet out;
  out.waysRead = ways.waysRead;
  out.waysDuplicated = ways.duplicates;
  out.nodesDuplicated = table.duplicates;
  constexpr std::uint32_t kMissing = std::numeric_limits<std::uint32_t>::max();
  std::vector<std::uint32_t> remap(table.slots.size(), kMissing);
  for (std::size_t k = 0; k < table.slots.size(); ++k) {
    if (table.state[k] == NodeTable::kInvalid && out.nodesInvalid++ == 0) out.firstInvalidNode = table.slots[k].id;
    if (table.state[k] == NodeTable::kValid) {
      remap[k] = static_cast<std::uint32_t>(out.nodes.size());
      out.nodes.push_back(table.slots[k]);
    }
  }
  for (std::size_t w = 0; w < ways.ways.size(); ++w) {
    OsmWay& way = ways.ways[w];
    bool usesInvalid = false;
    for (std::int64_t id : ways.wayRefs[w]) usesInvalid |= table.state[index.at(id)] == NodeTable::kInvalid;
    if (usesInvalid) {
      ++out.waysInvalidNode;
      continue;
    }
    way.nodes.reserve(ways.wayRefs[w].size());
    for (std::int64_t id : ways.wayRefs[w]) {
      const std::uint32_t k = remap[index.at(id)];
      if (k == kMissing) {
        ++out.nodeRefsMissing;
      } else {
        way.nodes.push_back(k);
      }
    }
    out.ways.push_back(std::move(way));
  }
  // Nodes used only by dropped ways stay in `nodes`: harmless, and their order is the file's.
  return out;
}

RoadSet readOsm(const std::filesystem::path& path, const std::unordered_set<std::string>& classes) {
  auto wayTags = [](const OsmTags& tags) {
    auto value = [&](const char* key) {
      const auto it = tags.find(key);
      return it == tags.end() ? std::string() : it->second;
    };
    return WayTags{value("highway"), value("oneway"), value("junction"), value("tunnel"),
                   value("bridge"),  value("name"),   value("ref"),      value("area")};
  };
  const OsmWayQuery query{{"highway", "oneway", "junction", "tunnel", "bridge", "name", "ref", "area"},
                          [&](const OsmTags& tags) {
                            return tags.contains("highway") && isKeptRoad(wayTags(tags), true, classes);
                          }};
  OsmWaySet osm = readOsmWays(path, query, kStage);

  RoadSet set;
  set.source = path.string();
  set.format = "osm";
  set.hasOsmNodeIds = true;
  set.nodes = std::move(osm.nodes);
  set.stats.waysRead = osm.waysRead;
  set.stats.waysOtherClass =
      osm.waysRead - static_cast<std::int64_t>(osm.ways.size()) - osm.waysDuplicated - osm.waysInvalidNode;
  set.stats.nodeRefsMissing = osm.nodeRefsMissing;
  set.stats.nodesDuplicated = osm.nodesDuplicated;
  set.stats.waysDuplicated = osm.waysDuplicated;
  set.stats.nodesInvalid = osm.nodesInvalid;
  set.stats.waysInvalidNode = osm.waysInvalidNode;
  for (OsmWay& selected : osm.ways) {
    RoadWay way;
    way.id = selected.id;
    setRoadTags(wayTags(selected.tags), way);
    way.nodes = std::move(selected.nodes);
    if (finishNodes(way)) {
      set.ways.push_back(std::move(way));
    } else {
      ++set.stats.waysDegenerate;
    }
  }
  if (set.stats.nodeRefsMissing > 0)
    set.warnings.push_back(std::to_string(set.stats.nodeRefsMissing) +
                           " way node references have no node in the file; they were dropped");
  if (osm.nodesDuplicated > 0)
    set.warnings.push_back(std::to_string(osm.nodesDuplicated) +
                           " node ids appear again with other coordinates; the first of each was used");
  if (osm.waysDuplicated > 0)
    set.warnings.push_back(std::to_string(osm.waysDuplicated) + " way ids appear again; the later ways were dropped");
  if (osm.nodesInvalid > 0)
    set.warnings.push_back(std::to_string(osm.nodesInvalid) + " nodes have an invalid location (the first: node " +
                           std::to_string(osm.firstInvalidNode) + "); the " + std::to_string(osm.waysInvalidNode) +
                           " ways using them were dropped");
  return set;
}

// ---------------------------------------------------------------------------------------------
// OGR vector input.

struct DatasetCloser {
  void operator()(GDALDataset* ds) const { GDALClose(ds); }
};

/// Local metric coordinates (equirectangular at the point's own latitude), good to well below
/// a millimetre over the 1 cm merge distance.
struct Metric {
  double x, y;
};
Metric metric(double lon, double lat) {
  constexpr double kMPerDeg = 6378137.0 * std::numbers::pi / 180.0;
  return {lon * kMPerDeg * std::cos(lat * std::numbers::pi / 180.0), lat * kMPerDeg};
}

/// A hash grid of points with cell size kCoincidentM.
class PointGrid {
 public:
  void insert(Metric p, std::uint32_t value) { cells_[key(cell(p.x), cell(p.y))].push_back({p, value}); }
  /// Every stored value within kCoincidentM of p.
  template <typename F>
  void near(Metric p, F&& f) const {
    const std::int64_t cx = cell(p.x), cy = cell(p.y);
    for (std::int64_t dy = -1; dy <= 1; ++dy)
      for (std::int64_t dx = -1; dx <= 1; ++dx) {
        const auto it = cells_.find(key(cx + dx, cy + dy));
        if (it == cells_.end()) continue;
        for (const auto& [q, v] : it->second)
          if (std::hypot(q.x - p.x, q.y - p.y) <= kCoincidentM) f(v);
      }
  }

 private:
  static std::int64_t cell(double v) { return static_cast<std::int64_t>(std::floor(v / kCoincidentM)); }
  static std::uint64_t key(std::int64_t x, std::int64_t y) {
    return static_cast<std::uint64_t>(x) * 0x9E3779B97F4A7C15ull ^ static_cast<std::uint64_t>(y);
  }
  std::unordered_map<std::uint64_t, std::vector<std::pair<Metric, std::uint32_t>>> cells_;
};

struct OgrLine {
  RoadWay way;
  std::vector<std::pair<double, double>> lonLat;
};

std::string fieldString(OGRFeature& f, int index) {
  if (index < 0 || !f.IsFieldSetAndNotNull(index)) return {};
  const char* s = f.GetFieldAsString(index);
  return s ? std::string(s) : std::string();
}

RoadSet readOgr(const std::filesystem::path& path, const std::unordered_set<std::string>& classes) {
  RoadSet set;
  set.source = path.string();
  GDALAllRegister();
  CPLErrorReset();
  std::unique_ptr<GDALDataset, DatasetCloser> ds(
      GDALDataset::Open(path.c_str(), GDAL_OF_VECTOR | GDAL_OF_READONLY));
  if (!ds) {
    const std::string msg = CPLGetLastErrorMsg();
    throw BakeError(ExitCode::RoadsUnreadable, kStage, path.string(),
                    "not a road file GDAL/OGR can read" + (msg.empty() ? std::string() : ": " + msg));
  }
  set.format = std::string("ogr:") + (ds->GetDriver() ? ds->GetDriver()->GetDescription() : "?");

  OGRSpatialReference wgs84;
  wgs84.importFromEPSG(4326);
  wgs84.SetAxisMappingStrategy(OAMS_TRADITIONAL_GIS_ORDER);

  std::vector<OgrLine> lines;
  bool anyLineLayer = false;
  for (int l = 0; l < ds->GetLayerCount(); ++l) {
    OGRLayer* layer = ds->GetLayer(l);
    if (layer == nullptr) continue;
    const OGRwkbGeometryType gtype = wkbFlatten(layer->GetGeomType());
    const bool maybeLines = gtype == wkbLineString || gtype == wkbMultiLineString || gtype == wkbUnknown ||
                            gtype == wkbGeometryCollection;
    if (!maybeLines) continue;
    OGRFeatureDefn* defn = layer->GetLayerDefn();
    const int iHighway = defn->GetFieldIndex("highway"), iOneway = defn->GetFieldIndex("oneway"),
              iJunction = defn->GetFieldIndex("junction"), iTunnel = defn->GetFieldIndex("tunnel"),
              iBridge = defn->GetFieldIndex("bridge"), iName = defn->GetFieldIndex("name"),
              iRef = defn->GetFieldIndex("ref"), iArea = defn->GetFieldIndex("area");
    int iId = defn->GetFieldIndex("osm_id");
    if (iId < 0) iId = defn->GetFieldIndex("id");
    const bool haveHighway = iHighway >= 0;

    TransformPtr toWgs;
    bool checkedSrs = false;
    std::int64_t counter = 0;
    layer->ResetReading();
    while (std::unique_ptr<OGRFeature> f{layer->GetNextFeature()}) {
      ++counter;
      const OGRGeometry* g = f->GetGeometryRef();
      if (g == nullptr) continue;
      std::vector<const OGRLineString*> parts;
      const OGRwkbGeometryType ft = wkbFlatten(g->getGeometryType());
      if (ft == wkbLineString) {
        parts.push_back(g->toLineString());
      } else if (ft == wkbMultiLineString) {
        for (const OGRLineString* p : *g->toMultiLineString()) parts.push_back(p);
      } else {
        continue;
      }
      anyLineLayer = true;
      if (!checkedSrs) {
        checkedSrs = true;
        const OGRSpatialReference* srs = layer->GetSpatialRef();
        if (srs == nullptr) srs = g->getSpatialReference();
        if (srs == nullptr || srs->IsEmpty())
          throw BakeError(ExitCode::RoadsNoCrs, kStage, path.string(),
                          std::string("layer '") + layer->GetName() + "' has no coordinate reference system");
        OGRSpatialReference source(*srs);
        source.SetAxisMappingStrategy(OAMS_TRADITIONAL_GIS_ORDER);
        toWgs.reset(OGRCreateCoordinateTransformation(&source, &wgs84));
        if (!toWgs)
          throw BakeError(ExitCode::RoadsNoCrs, kStage, path.string(),
                          std::string("layer '") + layer->GetName() + "': its CRS cannot be transformed to WGS84");
      }
      WayTags t{fieldString(*f, iHighway), fieldString(*f, iOneway), fieldString(*f, iJunction),
                fieldString(*f, iTunnel),  fieldString(*f, iBridge), fieldString(*f, iName),
                fieldString(*f, iRef),     fieldString(*f, iArea)};
      std::int64_t id = f->GetFID();
      if (iId >= 0 && f->IsFieldSetAndNotNull(iId)) id = f->GetFieldAsInteger64(iId);
      if (id == OGRNullFID) id = counter;
      for (const OGRLineString* part : parts) {
        ++set.stats.waysRead;
        OgrLine line;
        line.way.id = id;
        if (!isKeptRoad(t, haveHighway, classes)) {
          ++set.stats.waysOtherClass;
          continue;
        }
        setRoadTags(t, line.way);
        const int n = part->getNumPoints();
        std::vector<double> xs(static_cast<std::size_t>(n)), ys(static_cast<std::size_t>(n));
        for (int k = 0; k < n; ++k) {
          xs[static_cast<std::size_t>(k)] = part->getX(k);
          ys[static_cast<std::size_t>(k)] = part->getY(k);
        }
        std::vector<int> ok(static_cast<std::size_t>(n), 0);
        if (n > 0) toWgs->Transform(n, xs.data(), ys.data(), nullptr, ok.data());
        for (std::size_t k = 0; k < xs.size(); ++k)
          if (ok[k] && std::isfinite(xs[k]) && std::isfinite(ys[k])) line.lonLat.emplace_back(xs[k], ys[k]);
        lines.push_back(std::move(line));
      }
    }
  }
  if (!anyLineLayer)
    throw BakeError(ExitCode::RoadsEmpty, kStage, path.string(), "holds no LineString or MultiLineString features");

  // End points first: clusters of end points within 1 cm (union-find) become one node each.
  std::vector<Metric> ends;
  for (const auto& line : lines)
    if (line.lonLat.size() >= 2) {
      ends.push_back(metric(line.lonLat.front().first, line.lonLat.front().second));
      ends.push_back(metric(line.lonLat.back().first, line.lonLat.back().second));
    }
  std::vector<std::uint32_t> parent(ends.size());
  std::iota(parent.begin(), parent.end(), 0u);
  auto find = [&](std::uint32_t a) {
    while (parent[a] != a) a = parent[a] = parent[parent[a]];
    return a;
  };
  PointGrid grid;
  for (std::uint32_t k = 0; k < ends.size(); ++k) {
    grid.near(ends[k], [&](std::uint32_t other) {
      const std::uint32_t a = find(k), b = find(other);
      if (a != b) parent[std::max(a, b)] = std::min(a, b);
    });
    grid.insert(ends[k], k);
  }
  std::vector<std::int64_t> clusterNode(ends.size(), -1);  // root end -> RoadSet node index
  auto endNode = [&](std::uint32_t k, double lon, double lat) {
    const std::uint32_t root = find(k);
    if (clusterNode[root] < 0) {
      clusterNode[root] = static_cast<std::int64_t>(set.nodes.size());
      set.nodes.push_back({-static_cast<std::int64_t>(set.nodes.size()) - 1, lon, lat});
    }
    return static_cast<std::uint32_t>(clusterNode[root]);
  };

  std::uint32_t endIndex = 0;
  for (auto& line : lines) {
    if (line.lonLat.size() < 2) {
      ++set.stats.waysDegenerate;
      continue;
    }
    const std::uint32_t first = endIndex, last = endIndex + 1;
    endIndex += 2;
    RoadWay& way = line.way;
    const std::size_t n = line.lonLat.size();
    for (std::size_t k = 0; k < n; ++k) {
      const auto [lon, lat] = line.lonLat[k];
      if (k == 0 || k + 1 == n) {
        way.nodes.push_back(endNode(k == 0 ? first : last, lon, lat));
        continue;
      }
      // An interior vertex on an end point joins that end point's node.
      std::int64_t merged = -1;
      grid.near(metric(lon, lat), [&](std::uint32_t e) {
        if (merged < 0) merged = e;
      });
      if (merged >= 0) {
        ++set.stats.verticesMerged;
        way.nodes.push_back(endNode(static_cast<std::uint32_t>(merged), lon, lat));
      } else {
        way.nodes.push_back(static_cast<std::uint32_t>(set.nodes.size()));
        set.nodes.push_back({-static_cast<std::int64_t>(set.nodes.size()) - 1, lon, lat});
      }
    }
    if (finishNodes(way)) {
      set.ways.push_back(std::move(way));
    } else {
      ++set.stats.waysDegenerate;
    }
  }
  // Coincident end points merged, too.
  set.stats.verticesMerged += static_cast<std::int64_t>(ends.size()) -
                              std::count_if(clusterNode.begin(), clusterNode.end(), [](std::int64_t v) { return v >= 0; });
  return set;
}

/// The checks before a road file is opened. OGR reads directories (a Shapefile directory) and
/// GDAL /vsi paths; libosmium reads files on disk only. Returns what the path is.
InputKind checkRoadInput(const std::filesystem::path& path, bool osm, const std::string& stage) {
  const InputKind kind = inputKind(path);
  switch (kind) {
    case InputKind::Missing:
      throw BakeError(ExitCode::InputMissing, stage, path.string(), osm ? "no such OSM file" : "no such road file");
    case InputKind::Special:
      throw BakeError(ExitCode::RoadsUnreadable, stage, path.string(),
                      "is not a regular file (a FIFO, device or socket); give a file or a GDAL /vsi path");
    case InputKind::Directory:
      if (osm) throw BakeError(ExitCode::RoadsUnreadable, stage, path.string(), "is a directory, not an OSM file");
      break;
    case InputKind::GdalVirtual:
      if (osm)
        throw BakeError(ExitCode::RoadsUnreadable, stage, path.string(),
                        "OSM files are read from disk only, not through GDAL's /vsi paths (.osm.gz and .osm.bz2 "
                        "are read directly)");
      break;
    case InputKind::RegularFile:
      break;
  }
  return kind;
}

}  // namespace

bool isOsmFile(const std::filesystem::path& path) {
  const std::string name = lower(path.filename().string());
  for (const char* suffix : {".osm", ".osm.pbf", ".pbf", ".osm.bz2", ".osm.gz", ".o5m"})
    if (endsWith(name, suffix)) return true;
  return false;
}

std::vector<std::string> knownHighwayClasses() {
  std::vector<std::string> all = defaultCarHighwayClasses();
  for (const char* other : {"track", "road", "busway", "bus_guideway", "escape", "raceway", "pedestrian", "footway",
                            "cycleway", "bridleway", "path", "steps"})
    all.emplace_back(other);
  return all;
}

std::vector<std::string> defaultCarHighwayClasses() {
  return {"motorway",     "motorway_link", "trunk",        "trunk_link",   "primary",
          "primary_link", "secondary",     "secondary_link", "tertiary",   "tertiary_link",
          "unclassified", "residential",   "living_street", "service"};
}

int onewayDirection(const std::string& oneway, const std::string& highway, const std::string& junction) {
  const std::string v = lower(oneway);
  if (v == "yes" || v == "1" || v == "true") return 1;
  if (v == "-1" || v == "reverse") return -1;
  if (v == "no" || v == "false" || v == "0") return 0;
  if (v.empty()) {
    if (highway == "motorway" || highway == "motorway_link") return 1;
    if (junction == "roundabout" || junction == "circular") return 1;
  }
  return 0;  // reversible, alternating, unknown values: usable both ways
}

bool tagIsTrue(const std::string& value) {
  const std::string v = lower(value);
  return !(v.empty() || v == "no" || v == "false" || v == "0" || v == "f" || v == "n");
}

bool isRoadInputError(ExitCode code) {
  return code == ExitCode::RoadsUnreadable || code == ExitCode::RoadsNoCrs || code == ExitCode::RoadsEmpty;
}

OsmWaySet readOsmWays(const std::filesystem::path& path, const OsmWayQuery& query, const std::string& stage) {
  checkRoadInput(path, true, stage);
  try {
    return readOsmPasses(path, query);
  } catch (const BakeError&) {
    throw;
  } catch (const std::bad_alloc&) {
    throw BakeError(ExitCode::Internal, stage, path.string(), "out of memory reading OSM ways");
  } catch (const std::exception& e) {
    throw BakeError(ExitCode::RoadsUnreadable, stage, path.string(), std::string("not a readable OSM file: ") + e.what());
  }
}

RoadSet readRoads(const std::filesystem::path& path, const RoadReadOptions& options) {
  const bool osm = isOsmFile(path);
  const InputKind kind = checkRoadInput(path, osm, kStage);
  std::error_code ec;
  if (kind == InputKind::RegularFile && std::filesystem::file_size(path, ec) == 0)
    throw BakeError(ExitCode::RoadsEmpty, kStage, path.string(), "the road file is empty");
  const std::unordered_set<std::string> classes(options.highwayClasses.begin(), options.highwayClasses.end());

  RoadSet set;
  try {
    set = osm ? readOsm(path, classes) : readOgr(path, classes);
  } catch (const BakeError&) {
    throw;
  } catch (const std::bad_alloc&) {
    throw BakeError(ExitCode::Internal, kStage, path.string(), "out of memory reading roads");
  } catch (const std::exception& e) {
    throw BakeError(ExitCode::RoadsUnreadable, kStage, path.string(),
                    std::string(osm ? "not a readable OSM file: " : "cannot read roads: ") + e.what());
  }
  set.stats.waysKept = static_cast<std::int64_t>(set.ways.size());
  if (set.ways.empty())
    throw BakeError(ExitCode::RoadsEmpty, kStage, path.string(),
                    "no drivable road (of " + std::to_string(set.stats.waysRead) + " ways read)");
  return set;
}

RoadReadOutcome tryReadRoads(const std::filesystem::path& path, const RoadReadOptions& options) {
  RoadReadOutcome out;
  try {
    out.roads = readRoads(path, options);
  } catch (const BakeError& e) {
    out.error = e;
  } catch (const std::exception& e) {
    out.error = BakeError(ExitCode::Internal, kStage, path.string(), e.what());
  }
  return out;
}

}  // namespace clearroute::bake
