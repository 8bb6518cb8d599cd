// Route files (route_file.h): GeoJSON (bare LineString, Feature, FeatureCollection,
// GeometryCollection, MultiLineString joined) and GPX (trk/trkseg/trkpt, rte/rtept), the example
// files in tests/data/routes, and one clear error per kind of bad input.
#include <clearroute/route_file.h>

#include <gtest/gtest.h>

#include "test_support.h"

#include <cmath>
#include <fstream>
#include <string>

using namespace clearroute;

namespace {

std::filesystem::path dataDir() {
  return std::filesystem::path(CLEARROUTE_TEST_DATA) / "routes";
}

using Parser = Result<std::vector<Geodetic>> (*)(std::string_view, std::string_view, const RouteFileLimits&);

std::vector<Geodetic> parsed(Parser parse, const std::string& text) {
  auto r = parse(text, parse == &parseGpxRoute ? "r.gpx" : "r.geojson", {});
  EXPECT_TRUE(r.ok()) << r.errors.joinedErrors();
  return r.ok() ? *r.value : std::vector<Geodetic>{};
}

std::string parseError(Parser parse, const std::string& text, const RouteFileLimits& limits) {
  auto r = parse(text, parse == &parseGpxRoute ? "r.gpx" : "r.geojson", limits);
  EXPECT_FALSE(r.ok());
  EXPECT_EQ(r.errors.errors.size(), 1u);
  return r.errors.joinedErrors();
}

std::vector<Geodetic> geojson(const std::string& text) {
  return parsed(&parseGeoJsonRoute, text);
}
std::vector<Geodetic> gpx(const std::string& text) {
  return parsed(&parseGpxRoute, text);
}
std::string geojsonError(const std::string& text, const RouteFileLimits& limits = {}) {
  return parseError(&parseGeoJsonRoute, text, limits);
}
std::string gpxError(const std::string& text, const RouteFileLimits& limits = {}) {
  return parseError(&parseGpxRoute, text, limits);
}

const std::string kLine = R"({"type": "LineString", "coordinates": [[1.5, 42.5, 1000], [1.51, 42.51, 1010.5]]})";

std::string gpxDoc(const std::string& body) {
  return "<?xml version=\"1.0\"?>\n<gpx version=\"1.1\" xmlns=\"http://www.topografix.com/GPX/1/1\">" + body + "</gpx>";
}

}  // namespace

TEST(RouteFile, GeoJsonLineStringInEveryWrapping) {
  const std::vector<Geodetic> bare = geojson(kLine);
  ASSERT_EQ(bare.size(), 2u);
  EXPECT_EQ(bare[0].lonDeg, 1.5);
  EXPECT_EQ(bare[0].latDeg, 42.5);
  EXPECT_EQ(bare[1].heightM, 1010.5);
  const std::string feature = R"({"type": "Feature", "properties": {}, "geometry": )" + kLine + "}";
  const std::string collection = R"({"type": "FeatureCollection", "features": [
      {"type": "Feature", "properties": {}, "geometry": {"type": "Point", "coordinates": [1.5, 42.5]}},
      {"type": "Feature", "properties": {}, "geometry": null},
      )" + feature + "]}";
  const std::string geometries =
      R"({"type": "GeometryCollection", "geometries": [{"type": "Point", "coordinates": [1, 2]}, )" + kLine + "]}";
  for (const std::string& text : {feature, collection, geometries}) {
    const auto p = geojson(text);
    ASSERT_EQ(p.size(), 2u) << text;
    EXPECT_EQ(p[1].latDeg, 42.51);
    EXPECT_EQ(p[1].heightM, 1010.5);
  }
  // Two numbers: no height (NaN); a fourth number (a measure) is ignored.
  const auto flat = geojson(R"({"type": "LineString", "coordinates": [[1.5, 42.5], [1.51, 42.51, 7, 99]]})");
  ASSERT_EQ(flat.size(), 2u);
  EXPECT_TRUE(std::isnan(flat[0].heightM));
  EXPECT_EQ(flat[1].heightM, 7);
}

TEST(RouteFile, MultiLineStringJoinedWhenItsPartsConnect) {
  const auto joined = geojson(R"({"type": "MultiLineString", "coordinates": [
      [[1.5, 42.5], [1.51, 42.5]], [[1.51, 42.5], [1.52, 42.5], [1.53, 42.5]], [[1.5300000001, 42.5], [1.54, 42.5]]]})");
  ASSERT_EQ(joined.size(), 5u);  // shared points once
  EXPECT_EQ(joined[4].lonDeg, 1.54);
  EXPECT_EQ(geojsonError(R"({"type": "MultiLineString", "coordinates": [[[1.5, 42.5], [1.51, 42.5]],
      [[1.52, 42.5], [1.53, 42.5]]]})"),
            "r.geojson: the document: MultiLineString lines 0 and 1 do not connect (822.0 m apart); one continuous "
            "route expected");
}

TEST(RouteFile, GeoJsonBadInputNamesTheProblem) {
  EXPECT_EQ(geojsonError("{\"type\": \"LineString\", \"coordinates\": [[1, 2], [3, 4]"),
            "r.geojson: not JSON (syntax error at byte 54)");
  EXPECT_EQ(geojsonError("[1, 2]"), "r.geojson: not a GeoJSON object");
  EXPECT_EQ(geojsonError("{\"coordinates\": []}"), "r.geojson: not GeoJSON (no \"type\")");
  EXPECT_EQ(geojsonError(R"({"type": "Point", "coordinates": [1, 2]})"),
            "r.geojson: the document is a Point, not a LineString");
  EXPECT_EQ(geojsonError(R"({"type": "Feature", "geometry": null})"), "r.geojson: the Feature has no geometry");
  EXPECT_EQ(geojsonError(R"({"type": "FeatureCollection", "features": []})"), "r.geojson: no LineString");
  EXPECT_EQ(geojsonError(R"({"type": "FeatureCollection", "features": [{"type": "Feature", "geometry": )" + kLine +
                         R"(}, {"type": "Feature", "geometry": )" + kLine + "}]}"),
            "r.geojson: 2 LineStrings (feature 0 and feature 1...); one route expected");
  EXPECT_EQ(geojsonError(R"({"type": "LineString", "coordinates": [[1, 2], ["3", 4]]})"),
            "r.geojson: the document position 1: not an array of two or three numbers");
  EXPECT_EQ(geojsonError(R"({"type": "LineString", "coordinates": [[1, 2], [3]]})"),
            "r.geojson: the document position 1: not an array of two or three numbers");
  EXPECT_EQ(geojsonError(R"({"type": "LineString", "coordinates": [[1, 2], [3, 95]]})"),
            "r.geojson: the document position 1: latitude 95.000000 outside [-90, 90]");
  EXPECT_EQ(geojsonError(R"({"type": "LineString", "coordinates": [[1, 2], [-181, 5]]})"),
            "r.geojson: the document position 1: longitude -181.000000 outside [-180, 180]");
  EXPECT_EQ(geojsonError(R"({"type": "LineString", "coordinates": [[1, 2]]})"),
            "r.geojson: the document: a LineString needs at least two positions");
  EXPECT_EQ(geojsonError(R"({"type": "LineString"})"), "r.geojson: the document: a LineString needs \"coordinates\"");
  EXPECT_EQ(geojsonError(R"({"type": "Curve", "coordinates": []})"),
            "r.geojson: the document: unknown geometry type \"Curve\"");
  RouteFileLimits few;
  few.maxPoints = 1;
  EXPECT_EQ(geojsonError(kLine, few), "r.geojson: more than 1 points");
  RouteFileLimits small;
  small.maxBytes = 10;
  EXPECT_EQ(geojsonError(kLine, small),
            "r.geojson: " + std::to_string(kLine.size()) + " bytes; at most 10 bytes are accepted");
}

TEST(RouteFile, GpxTrackAndRoute) {
  const auto track = gpx(gpxDoc(R"(<trk><name>x</name><trkseg>
      <trkpt lat="42.5" lon="1.5"><ele>1000.5</ele><time>2026-01-01T00:00:00Z</time></trkpt>
      <trkpt lat="42.51" lon="1.51"/></trkseg></trk>)"));
  ASSERT_EQ(track.size(), 2u);
  EXPECT_EQ(track[0].latDeg, 42.5);
  EXPECT_EQ(track[0].lonDeg, 1.5);
  EXPECT_EQ(track[0].heightM, 1000.5);
  EXPECT_TRUE(std::isnan(track[1].heightM));
  const auto route = gpx(gpxDoc(R"(<wpt lat="1" lon="2"/><rte><rtept lat="42.5" lon="1.5"/>
      <rtept lat="42.6" lon="1.6"><ele>12</ele></rtept><rtept lat="42.7" lon="1.7"/></rte>)"));
  ASSERT_EQ(route.size(), 3u);
  EXPECT_EQ(route[1].heightM, 12);
  // A namespace prefix, GPX 1.0.
  const auto prefixed = gpx(R"(<g:gpx xmlns:g="http://www.topografix.com/GPX/1/0"><g:trk><g:trkseg>
      <g:trkpt lat="42.5" lon="1.5"/><g:trkpt lat="42.6" lon="1.6"/></g:trkseg></g:trk></g:gpx>)");
  EXPECT_EQ(prefixed.size(), 2u);
  // An empty track beside the route is not a second route.
  EXPECT_EQ(gpx(gpxDoc(R"(<trk><trkseg/></trk><rte><rtept lat="42.5" lon="1.5"/><rtept lat="42.6" lon="1.6"/></rte>)"))
                .size(),
            2u);
}

TEST(RouteFile, GpxBadInputNamesTheProblem) {
  EXPECT_EQ(gpxError("<gpx><trk></gpx>"), "r.gpx: not XML (mismatched tag at line 1)");
  EXPECT_EQ(gpxError("<kml></kml>"), "r.gpx: not GPX (the root element is <kml>)");
  EXPECT_EQ(gpxError(gpxDoc("<wpt lat=\"1\" lon=\"2\"/>")),
            "r.gpx: no track (trk/trkseg/trkpt) or route (rte/rtept) with points");
  const std::string seg = R"(<trkseg><trkpt lat="42.5" lon="1.5"/><trkpt lat="42.6" lon="1.6"/></trkseg>)";
  EXPECT_EQ(gpxError(gpxDoc("<trk>" + seg + "</trk><trk>" + seg + "</trk>")),
            "r.gpx: several tracks or routes (2 tracks, 0 routes so far); one route expected");
  EXPECT_EQ(gpxError(gpxDoc("<trk>" + seg + R"(</trk><rte><rtept lat="1" lon="1"/></rte>)")),
            "r.gpx: several tracks or routes (1 tracks, 1 routes so far); one route expected");
  EXPECT_EQ(gpxError(gpxDoc(R"(<trk><trkseg><trkpt lon="1.5"/></trkseg></trk>)")), "r.gpx: trkpt 0: no lat attribute");
  EXPECT_EQ(gpxError(gpxDoc(R"(<trk><trkseg><trkpt lat="north" lon="1.5"/></trkseg></trk>)")),
            "r.gpx: trkpt 0: lat \"north\" is not a number");
  EXPECT_EQ(gpxError(gpxDoc(R"(<rte><rtept lat="42" lon="1"/><rtept lat="91" lon="1.5"/></rte>)")),
            "r.gpx: rtept 1: latitude 91.000000 outside [-90, 90]");
  EXPECT_EQ(gpxError(gpxDoc(R"(<rte><rtept lat="42" lon="1"><ele>high</ele></rtept></rte>)")),
            "r.gpx: rtept 0: <ele> \"high\" is not a number");
  EXPECT_EQ(gpxError(gpxDoc(R"(<rte><rtept lat="42" lon="1"/></rte>)")),
            "r.gpx: 1 point(s); a route needs at least two");
  EXPECT_EQ(gpxError(gpxDoc(R"(<trk><trkseg><trkpt lat="42.5" lon="1.5"/><trkpt lat="42.6" lon="1.6"/></trkseg>
      <trkseg><trkpt lat="42.7" lon="1.6"/><trkpt lat="42.8" lon="1.6"/></trkseg></trk>)")),
            "r.gpx: track segments 0 and 1 do not connect (11108.6 m apart); one continuous route expected");
  // Entity expansion (a "billion laughs") never starts: a DOCTYPE is refused.
  EXPECT_EQ(gpxError(R"(<?xml version="1.0"?><!DOCTYPE gpx [<!ENTITY a "aaaaaaaaaa"><!ENTITY b "&a;&a;&a;&a;">]>
      <gpx><trk><name>&b;</name></trk></gpx>)"),
            "r.gpx: a DOCTYPE is not accepted");
  RouteFileLimits few;
  few.maxPoints = 1;
  EXPECT_EQ(gpxError(gpxDoc("<trk>" + seg + "</trk>"), few), "r.gpx: more than 1 points");
}

TEST(RouteFile, ExampleFilesAgree) {
  auto a = readRouteFile(dataDir() / "example.geojson");
  auto b = readRouteFile(dataDir() / "example.gpx");
  ASSERT_TRUE(a.ok()) << a.errors.joinedErrors();
  ASSERT_TRUE(b.ok()) << b.errors.joinedErrors();
  ASSERT_EQ(a.value->size(), 5u);
  ASSERT_EQ(b.value->size(), 5u);
  for (std::size_t k = 0; k < 5; ++k) {
    EXPECT_EQ((*a.value)[k].latDeg, (*b.value)[k].latDeg) << k;
    EXPECT_EQ((*a.value)[k].lonDeg, (*b.value)[k].lonDeg) << k;
    EXPECT_EQ(std::isnan((*a.value)[k].heightM), std::isnan((*b.value)[k].heightM)) << k;
    if (!std::isnan((*a.value)[k].heightM)) {
      EXPECT_EQ((*a.value)[k].heightM, (*b.value)[k].heightM) << k;
    }
  }
  EXPECT_TRUE(std::isnan((*a.value)[2].heightM));
}

TEST(RouteFile, ReadRouteFileTellsTheFormatByContent) {
  const auto dir = test::scratchDir("route_file");
  auto write = [&](const std::string& name, const std::string& text) {
    std::ofstream(dir / name, std::ios::binary) << text;
    return dir / name;
  };
  // The name does not decide: GeoJSON in a .gpx file is read as GeoJSON; a byte order mark is fine.
  auto r = readRouteFile(write("misnamed.gpx", "\xEF\xBB\xBF \n" + kLine));
  ASSERT_TRUE(r.ok()) << r.errors.joinedErrors();
  EXPECT_EQ(r.value->size(), 2u);
  const auto empty = write("empty.json", " \n");
  EXPECT_EQ(readRouteFile(empty).errors.joinedErrors(), empty.string() + ": empty");
  const auto csv = write("route.csv", "lat,lon\n42.5,1.5\n");
  EXPECT_EQ(readRouteFile(csv).errors.joinedErrors(), csv.string() + ": neither GeoJSON nor GPX");
  EXPECT_EQ(readRouteFile(dir / "missing.geojson")
                .errors.joinedErrors()
                .rfind((dir / "missing.geojson").string() + ": cannot read: ", 0),
            0u);
  RouteFileLimits small;
  small.maxBytes = 16;
  const auto big = write("big.geojson", kLine);
  EXPECT_EQ(readRouteFile(big, small).errors.joinedErrors(),
            big.string() + ": " + std::to_string(kLine.size()) + " bytes; at most 16 bytes are accepted");
}
