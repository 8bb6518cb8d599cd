// Route files (route_file.h): GeoJSON through nlohmann_json, GPX through expat. Both readers end
// in the same checks (coordinates, ranges, joining of parts, point caps).
#include <clearroute/route_file.h>

#include <expat.h>
#include <nlohmann/json.hpp>

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <fstream>
#include <iterator>
#include <optional>
#include <string>
#include <utility>

namespace clearroute {
namespace {

using nlohmann::json;
using Line = std::vector<Geodetic>;

std::string fixed(double v, int decimals) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*f", decimals, v);
  return buf;
}

std::string mib(std::size_t bytes) {
  if (bytes < (std::size_t{1} << 20)) return std::to_string(bytes) + " bytes";
  return fixed(static_cast<double>(bytes) / (1 << 20), 1) + " MiB";
}

/// The error of a file too large for `limits`; empty when it is not.
std::string sizeError(std::size_t bytes, const RouteFileLimits& limits) {
  if (bytes <= limits.maxBytes) return {};
  return mib(bytes) + "; at most " + mib(limits.maxBytes) + " are accepted";
}

/// The range checks every point passes; empty when fine.
std::string checkPoint(const Geodetic& p) {
  if (!std::isfinite(p.latDeg) || !std::isfinite(p.lonDeg) || std::isinf(p.heightM)) return "a non-finite coordinate";
  if (std::abs(p.latDeg) > 90) return "latitude " + fixed(p.latDeg, 6) + " outside [-90, 90]";
  if (std::abs(p.lonDeg) > 180) return "longitude " + fixed(p.lonDeg, 6) + " outside [-180, 180]";
  return {};
}

double chordM(const Geodetic& a, const Geodetic& b) {
  const Ecef p = geodeticToEcef({a.latDeg, a.lonDeg, std::isfinite(a.heightM) ? a.heightM : 0});
  const Ecef q = geodeticToEcef({b.latDeg, b.lonDeg, std::isfinite(b.heightM) ? b.heightM : 0});
  return std::sqrt((p.x - q.x) * (p.x - q.x) + (p.y - q.y) * (p.y - q.y) + (p.z - q.z) * (p.z - q.z));
}

/// Joins consecutive parts that connect (kRoutePartJoinM); `what` names them in messages
/// ("MultiLineString line", "track segment"). Empty parts are skipped.
Result<Line> joinParts(std::vector<Line> parts, const std::string& prefix, const std::string& what) {
  Line out;
  std::size_t previous = 0;
  for (std::size_t k = 0; k < parts.size(); ++k) {
    Line& part = parts[k];
    if (part.empty()) continue;
    if (out.empty()) {
      out = std::move(part);
      previous = k;
      continue;
    }
    const double gap = chordM(out.back(), part.front());
    if (gap > kRoutePartJoinM)
      return Result<Line>::failure(prefix + what + "s " + std::to_string(previous) + " and " + std::to_string(k) +
                                   " do not connect (" + fixed(gap, 1) + " m apart); one continuous route expected");
    out.insert(out.end(), part.begin() + 1, part.end());
    previous = k;
  }
  return Result<Line>{std::move(out), {}};
}

/// The final checks of both readers.
Result<Line> finish(Result<Line> line, const std::string& prefix, const RouteFileLimits& limits) {
  if (!line.ok()) return line;
  if (line.value->size() < 2)
    return Result<Line>::failure(prefix + std::to_string(line.value->size()) + " point(s); a route needs at least two");
  if (line.value->size() > limits.maxPoints)
    return Result<Line>::failure(prefix + "more than " + std::to_string(limits.maxPoints) + " points");
  return line;
}

// --- GeoJSON ---

/// A line geometry found in the document, with where it was ("feature 3").
struct Found {
  std::string where;
  Line points;
};

class GeoJsonReader {
 public:
  explicit GeoJsonReader(const RouteFileLimits& limits) : limits_(limits) {}

  /// Collects the line geometries of `geometry`; an error string when it is malformed. `top`:
  /// the document itself is this geometry (a Point there is an error, not something to skip).
  std::string collect(const json& geometry, const std::string& where, bool top) {
    if (geometry.is_null()) return top ? where + " has no geometry" : std::string{};
    if (!geometry.is_object()) return where + ": a geometry must be an object";
    const auto type = geometry.find("type");
    if (type == geometry.end() || !type->is_string()) return where + ": no \"type\"";
    const std::string t = type->get<std::string>();
    if (t == "LineString") return line(geometry, where);
    if (t == "MultiLineString") return multiLine(geometry, where);
    if (t == "GeometryCollection") {
      const auto g = geometry.find("geometries");
      if (g == geometry.end() || !g->is_array()) return where + ": a GeometryCollection needs \"geometries\"";
      for (std::size_t k = 0; k < g->size(); ++k)
        if (auto e = collect((*g)[k], where + " geometry " + std::to_string(k), false); !e.empty()) return e;
      return {};
    }
    if (t == "Point" || t == "MultiPoint" || t == "Polygon" || t == "MultiPolygon")
      return top ? where + " is a " + t + ", not a LineString" : std::string{};
    return where + ": unknown geometry type \"" + t + "\"";
  }

  std::vector<Found> found;

 private:
  /// Positions of one coordinate array.
  std::string positions(const json& coords, const std::string& where, Line& out) {
    if (!coords.is_array()) return where + ": \"coordinates\" must be an array";
    for (std::size_t k = 0; k < coords.size(); ++k) {
      const json& p = coords[k];
      const std::string at = where + " position " + std::to_string(k);
      if (!p.is_array() || p.size() < 2) return at + ": not an array of two or three numbers";
      for (std::size_t c = 0; c < std::min<std::size_t>(p.size(), 3); ++c)
        if (!p[c].is_number()) return at + ": not an array of two or three numbers";
      Geodetic g{p[1].get<double>(), p[0].get<double>(), p.size() >= 3 ? p[2].get<double>() : std::nan("")};
      if (const std::string bad = checkPoint(g); !bad.empty()) return at + ": " + bad;
      if (++points_ > limits_.maxPoints) return "more than " + std::to_string(limits_.maxPoints) + " points";
      out.push_back(g);
    }
    return {};
  }

  std::string line(const json& geometry, const std::string& where) {
    const auto c = geometry.find("coordinates");
    if (c == geometry.end()) return where + ": a LineString needs \"coordinates\"";
    Found f{where, {}};
    if (auto e = positions(*c, where, f.points); !e.empty()) return e;
    if (f.points.size() < 2) return where + ": a LineString needs at least two positions";
    found.push_back(std::move(f));
    return {};
  }

  std::string multiLine(const json& geometry, const std::string& where) {
    const auto c = geometry.find("coordinates");
    if (c == geometry.end() || !c->is_array()) return where + ": a MultiLineString needs \"coordinates\"";
    std::vector<Line> parts(c->size());
    for (std::size_t k = 0; k < c->size(); ++k) {
      const std::string part = where + " line " + std::to_string(k);
      if (auto e = positions((*c)[k], part, parts[k]); !e.empty()) return e;
      if (parts[k].size() < 2) return part + ": a line needs at least two positions";
    }
    auto joined = joinParts(std::move(parts), "", where + ": MultiLineString line");
    if (!joined.ok()) return joined.errors.joinedErrors();
    found.push_back({where, std::move(*joined.value)});
    return {};
  }

  const RouteFileLimits& limits_;
  std::size_t points_ = 0;
};

// --- GPX ---

class GpxReader {
 public:
  explicit GpxReader(const RouteFileLimits& limits) : limits_(limits) {}

  std::string error;             // set by the handlers, which then stop the parser
  std::vector<Line> trackParts;  // the first track with points: its segments
  Line route;                    // the first route with points
  int tracks = 0, routes = 0;    // tracks and routes with points

  static void XMLCALL start(void* self, const XML_Char* name, const XML_Char** attrs) {
    static_cast<GpxReader*>(self)->onStart(localName(name), attrs);
  }
  static void XMLCALL end(void* self, const XML_Char* name) { static_cast<GpxReader*>(self)->onEnd(localName(name)); }
  static void XMLCALL text(void* self, const XML_Char* s, int len) {
    auto* r = static_cast<GpxReader*>(self);
    if (r->inEle_ && r->ele_.size() < 64) r->ele_.append(s, static_cast<std::size_t>(std::min(len, 64)));
  }
  static void XMLCALL doctype(void* self, const XML_Char*, const XML_Char*, const XML_Char*, int) {
    static_cast<GpxReader*>(self)->fail("a DOCTYPE is not accepted");
  }

  XML_Parser parser = nullptr;

 private:
  static std::string localName(const XML_Char* name) {
    const std::string n(name);
    const auto colon = n.rfind(':');
    return colon == std::string::npos ? n : n.substr(colon + 1);
  }

  void fail(std::string message) {
    if (error.empty()) error = std::move(message);
    XML_StopParser(parser, XML_FALSE);
  }

  bool under(std::initializer_list<const char*> path) const {  // the open elements, outermost first
    if (stack_.size() != path.size()) return false;
    std::size_t k = 0;
    for (const char* p : path)
      if (stack_[k++] != p) return false;
    return true;
  }

  void onStart(const std::string& name, const XML_Char** attrs) {
    stack_.push_back(name);
    if (stack_.size() == 1 && name != "gpx") return fail("not GPX (the root element is <" + name + ">)");
    if (under({"gpx", "trk"})) {
      currentParts_.clear();
      trackPoints_ = 0;
    } else if (under({"gpx", "trk", "trkseg"})) {
      currentParts_.emplace_back();
    } else if (under({"gpx", "rte"})) {
      currentRoute_.clear();
      routePoints_ = 0;
    } else if (under({"gpx", "trk", "trkseg", "trkpt"}) || under({"gpx", "rte", "rtept"})) {
      startPoint(name, attrs);
    } else if (inPoint_ && stack_.size() == pointDepth_ + 1 && name == "ele") {
      inEle_ = true;
      ele_.clear();
    }
  }

  void onEnd(const std::string& name) {
    if (inEle_ && name == "ele") {
      inEle_ = false;
      const auto h = number(ele_);
      if (!h) return fail(pointName_ + ": <ele> \"" + ele_ + "\" is not a number");
      point_.heightM = *h;
    } else if (inPoint_ && stack_.size() == pointDepth_) {
      inPoint_ = false;
      if (const std::string bad = checkPoint(point_); !bad.empty()) return fail(pointName_ + ": " + bad);
      if (++allPoints_ > limits_.maxPoints) return fail("more than " + std::to_string(limits_.maxPoints) + " points");
      if (name == "trkpt") {
        if (trackPoints_++ == 0 && ++tracks + routes > 1) return fail(several());
        currentParts_.back().push_back(point_);
      } else {
        if (routePoints_++ == 0 && tracks + ++routes > 1) return fail(several());
        currentRoute_.push_back(point_);
      }
    } else if (under({"gpx", "trk"}) && trackPoints_ > 0) {
      trackParts = std::move(currentParts_);
    } else if (under({"gpx", "rte"}) && routePoints_ > 0) {
      route = std::move(currentRoute_);
    }
    stack_.pop_back();
  }

  std::string several() const {
    return "several tracks or routes (" + std::to_string(tracks) + " tracks, " + std::to_string(routes) +
           " routes so far); one route expected";
  }

  void startPoint(const std::string& name, const XML_Char** attrs) {
    inPoint_ = true;
    pointDepth_ = stack_.size();
    pointName_ = name + " " + std::to_string(allPoints_);
    point_ = Geodetic{std::nan(""), std::nan(""), std::nan("")};
    bool lat = false, lon = false;
    for (std::size_t k = 0; attrs[k] != nullptr; k += 2) {
      const std::string key = attrs[k];
      if (key != "lat" && key != "lon") continue;
      const auto v = number(attrs[k + 1]);
      if (!v) return fail(pointName_ + ": " + key + " \"" + std::string(attrs[k + 1]) + "\" is not a number");
      (key == "lat" ? point_.latDeg : point_.lonDeg) = *v;
      (key == "lat" ? lat : lon) = true;
    }
    if (!lat || !lon) return fail(pointName_ + ": no " + std::string(lat ? "lon" : "lat") + " attribute");
  }

  /// A decimal number filling the whole string (blanks around it allowed), finite.
  static std::optional<double> number(const std::string& s) {
    const char* begin = s.c_str();
    char* end = nullptr;
    errno = 0;
    const double v = std::strtod(begin, &end);
    if (end == begin || errno == ERANGE || !std::isfinite(v)) return std::nullopt;
    while (*end == ' ' || *end == '\t' || *end == '\n' || *end == '\r') ++end;
    if (*end != '\0') return std::nullopt;
    return v;
  }

  const RouteFileLimits& limits_;
  std::vector<std::string> stack_;
  std::vector<Line> currentParts_;  // the open track's segments
  Line currentRoute_;               // the open route's points
  std::size_t trackPoints_ = 0, routePoints_ = 0, allPoints_ = 0;
  bool inPoint_ = false, inEle_ = false;
  std::size_t pointDepth_ = 0;
  std::string pointName_, ele_;
  Geodetic point_;
};

}  // namespace

Result<std::vector<Geodetic>> parseGeoJsonRoute(std::string_view text, std::string_view name,
                                                const RouteFileLimits& limits) {
  const std::string prefix = std::string(name) + ": ";
  if (const std::string e = sizeError(text.size(), limits); !e.empty()) return Result<Line>::failure(prefix + e);
  try {
    json doc;
    try {
      doc = json::parse(text);
    } catch (const json::parse_error& e) {
      return Result<Line>::failure(prefix + "not JSON (syntax error at byte " + std::to_string(e.byte) + ")");
    }
    if (!doc.is_object()) return Result<Line>::failure(prefix + "not a GeoJSON object");
    const auto type = doc.find("type");
    if (type == doc.end() || !type->is_string()) return Result<Line>::failure(prefix + "not GeoJSON (no \"type\")");
    GeoJsonReader reader(limits);
    std::string error;
    const std::string t = type->get<std::string>();
    if (t == "FeatureCollection") {
      const auto features = doc.find("features");
      if (features == doc.end() || !features->is_array())
        return Result<Line>::failure(prefix + "a FeatureCollection needs \"features\"");
      for (std::size_t k = 0; k < features->size() && error.empty(); ++k) {
        const json& f = (*features)[k];
        const std::string where = "feature " + std::to_string(k);
        if (!f.is_object() || !f.contains("geometry")) {
          error = where + " is not a Feature";
          break;
        }
        error = reader.collect(f["geometry"], where, false);
      }
    } else if (t == "Feature") {
      if (!doc.contains("geometry")) return Result<Line>::failure(prefix + "the Feature has no \"geometry\"");
      error = reader.collect(doc["geometry"], "the Feature", true);
    } else {
      error = reader.collect(doc, "the document", true);
    }
    if (!error.empty()) return Result<Line>::failure(prefix + error);
    if (reader.found.empty()) return Result<Line>::failure(prefix + "no LineString");
    if (reader.found.size() > 1)
      return Result<Line>::failure(prefix + std::to_string(reader.found.size()) + " LineStrings (" +
                                   reader.found[0].where + " and " + reader.found[1].where +
                                   "...); one route expected");
    return finish(Result<Line>{std::move(reader.found[0].points), {}}, prefix, limits);
  } catch (const std::exception& e) {
    return Result<Line>::failure(prefix + "unreadable GeoJSON: " + e.what());
  }
}

Result<std::vector<Geodetic>> parseGpxRoute(std::string_view text, std::string_view name,
                                            const RouteFileLimits& limits) {
  const std::string prefix = std::string(name) + ": ";
  if (const std::string e = sizeError(text.size(), limits); !e.empty()) return Result<Line>::failure(prefix + e);
  try {
    GpxReader reader(limits);
    XML_Parser parser = XML_ParserCreate(nullptr);
    if (parser == nullptr) return Result<Line>::failure(prefix + "out of memory");
    reader.parser = parser;
    XML_SetUserData(parser, &reader);
    XML_SetElementHandler(parser, &GpxReader::start, &GpxReader::end);
    XML_SetCharacterDataHandler(parser, &GpxReader::text);
    XML_SetStartDoctypeDeclHandler(parser, &GpxReader::doctype);
    const XML_Status status = XML_Parse(parser, text.data(), static_cast<int>(text.size()), XML_TRUE);
    std::string xmlError;
    if (status == XML_STATUS_ERROR && reader.error.empty())
      xmlError = std::string(XML_ErrorString(XML_GetErrorCode(parser))) + " at line " +
                 std::to_string(XML_GetCurrentLineNumber(parser));
    XML_ParserFree(parser);
    if (!reader.error.empty()) return Result<Line>::failure(prefix + reader.error);
    if (!xmlError.empty()) return Result<Line>::failure(prefix + "not XML (" + xmlError + ")");
    if (reader.tracks + reader.routes == 0)
      return Result<Line>::failure(prefix + "no track (trk/trkseg/trkpt) or route (rte/rtept) with points");
    if (reader.routes == 1) return finish(Result<Line>{std::move(reader.route), {}}, prefix, limits);
    return finish(joinParts(std::move(reader.trackParts), prefix, "track segment"), prefix, limits);
  } catch (const std::exception& e) {
    return Result<Line>::failure(prefix + "unreadable GPX: " + e.what());
  }
}

Result<std::vector<Geodetic>> readRouteFile(const std::filesystem::path& path, const RouteFileLimits& limits) {
  const std::string name = path.string();
  std::error_code ec;
  const auto size = std::filesystem::file_size(path, ec);
  if (ec) return Result<Line>::failure(name + ": cannot read: " + ec.message());
  if (const std::string e = sizeError(size, limits); !e.empty()) return Result<Line>::failure(name + ": " + e);
  std::ifstream in(path, std::ios::binary);
  std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  if (!in.good() && !in.eof()) return Result<Line>::failure(name + ": cannot read");
  std::size_t k = text.compare(0, 3, "\xEF\xBB\xBF") == 0 ? 3 : 0;  // a UTF-8 byte order mark
  while (k < text.size() && (text[k] == ' ' || text[k] == '\t' || text[k] == '\n' || text[k] == '\r')) ++k;
  if (k < text.size() && text[k] == '{') return parseGeoJsonRoute(text, name, limits);
  if (k < text.size() && text[k] == '<') return parseGpxRoute(text, name, limits);
  return Result<Line>::failure(name + (k == text.size() ? ": empty" : ": neither GeoJSON nor GPX"));
}

}  // namespace clearroute
