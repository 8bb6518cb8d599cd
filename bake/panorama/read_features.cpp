// Reading panorama features: OSM ski pistes and aerialways through the bake's libosmium way
// reader (bake::readOsmWays, read_roads.h: ways first, then only the nodes they use), and any
// OGR vector file.
#include "panorama_features.h"
#include "read_roads.h"

#include <gdal_priv.h>
#include <ogrsf_frmts.h>

#include <memory>
#include <optional>
#include <stdexcept>

namespace clearroute::panorama {
namespace {

/// The panorama kind of an OSM way from its piste:type and aerialway tags, if it is one asked for.
std::optional<FeatureKind> osmFeatureKind(const bake::OsmTags& tags, bool pistes, bool lifts) {
  if (pistes && tags.contains("piste:type")) return FeatureKind::Piste;
  const auto aerialway = tags.find("aerialway");
  if (lifts && aerialway != tags.end() && aerialway->second != "station" && aerialway->second != "pylon")
    return FeatureKind::Lift;
  return std::nullopt;
}

struct DatasetCloser {
  void operator()(GDALDataset* ds) const { GDALClose(ds); }
};

void addLine(const OGRLineString& line, const GeoFeature& proto, std::vector<GeoFeature>& out) {
  GeoFeature f = proto;
  for (int k = 0; k < line.getNumPoints(); ++k) f.lonLat.push_back({line.getX(k), line.getY(k)});
  if (f.lonLat.size() >= 2) out.push_back(std::move(f));
}

void addGeometry(const OGRGeometry* g, const GeoFeature& proto, std::vector<GeoFeature>& out) {
  if (g == nullptr) return;
  switch (wkbFlatten(g->getGeometryType())) {
    case wkbLineString: addLine(*g->toLineString(), proto, out); break;
    case wkbPolygon:
      if (const OGRLinearRing* ring = g->toPolygon()->getExteriorRing()) addLine(*ring, proto, out);
      break;
    case wkbMultiLineString:
    case wkbMultiPolygon:
    case wkbGeometryCollection:
      for (const OGRGeometry* part : *g->toGeometryCollection()) addGeometry(part, proto, out);
      break;
    default: break;  // points carry no line to show
  }
}

}  // namespace

std::vector<GeoFeature> readOsmFeatures(const std::filesystem::path& path, bool pistes, bool lifts,
                                        const FeatureWeights& weights) {
  const bake::OsmWayQuery query{{"piste:type", "aerialway", "name"}, [&](const bake::OsmTags& tags) {
                                  return osmFeatureKind(tags, pistes, lifts).has_value();
                                }};
  const bake::OsmWaySet osm = bake::readOsmWays(path, query, "panorama_features");
  std::vector<GeoFeature> out;
  for (const bake::OsmWay& way : osm.ways) {
    GeoFeature f;
    f.kind = *osmFeatureKind(way.tags, pistes, lifts);
    f.weight = f.kind == FeatureKind::Piste ? weights.piste : weights.lift;
    const auto name = way.tags.find("name");
    f.name = name != way.tags.end() ? name->second : "way " + std::to_string(way.id);
    for (std::uint32_t n : way.nodes) f.lonLat.push_back({osm.nodes[n].lonDeg, osm.nodes[n].latDeg});
    if (f.lonLat.size() >= 2) out.push_back(std::move(f));  // refs without a node in the extract are dropped
  }
  return out;
}

std::vector<GeoFeature> readVectorFeatures(const std::filesystem::path& path, const FeatureWeights& weights) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) throw std::runtime_error(path.string() + ": no such feature file");
  GDALAllRegister();
  std::unique_ptr<GDALDataset, DatasetCloser> ds(
      static_cast<GDALDataset*>(GDALOpenEx(path.string().c_str(), GDAL_OF_VECTOR | GDAL_OF_READONLY, nullptr, nullptr, nullptr)));
  if (!ds) throw std::runtime_error(path.string() + ": not a vector file GDAL/OGR can read");
  OGRSpatialReference wgs84;
  wgs84.importFromEPSG(4326);
  wgs84.SetAxisMappingStrategy(OAMS_TRADITIONAL_GIS_ORDER);  // x = lon, y = lat
  std::vector<GeoFeature> out;
  for (OGRLayer* layer : ds->GetLayers()) {
    const OGRSpatialReference* srs = layer->GetSpatialRef();
    std::unique_ptr<OGRCoordinateTransformation> ct;
    if (srs != nullptr && !srs->IsSame(&wgs84)) {
      ct.reset(OGRCreateCoordinateTransformation(srs, &wgs84));
      if (!ct) throw std::runtime_error(path.string() + ": cannot transform layer " + layer->GetName() + " to WGS84");
    }
    const int importance = layer->GetLayerDefn()->GetFieldIndex("importance");
    const int nameField = layer->GetLayerDefn()->GetFieldIndex("name");
    layer->ResetReading();
    while (OGRFeature* raw = layer->GetNextFeature()) {
      std::unique_ptr<OGRFeature> feature(raw);
      GeoFeature proto;
      proto.kind = FeatureKind::File;
      proto.weight = weights.file;
      if (importance >= 0 && feature->IsFieldSetAndNotNull(importance)) {
        const double w = feature->GetFieldAsDouble(importance);
        if (w > 0 && w <= 1) proto.weight = w;
      }
      proto.name = nameField >= 0 && feature->IsFieldSetAndNotNull(nameField)
                       ? std::string(feature->GetFieldAsString(nameField))
                       : path.filename().string() + " feature " + std::to_string(feature->GetFID());
      OGRGeometry* g = feature->GetGeometryRef();
      if (g == nullptr) continue;
      if (ct && g->transform(ct.get()) != OGRERR_NONE)
        throw std::runtime_error(path.string() + ": a geometry cannot be transformed to WGS84");
      addGeometry(g, proto, out);
    }
  }
  return out;
}

}  // namespace clearroute::panorama
