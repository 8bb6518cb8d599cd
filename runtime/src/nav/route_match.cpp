// Matching a route polyline to the baked roads (route_match.h): candidates from a grid index over
// the graph's segments, a Viterbi pass over them with shortest-path steps, gaps where no road is
// near. The hidden Markov model is that of Newson & Krumm 2009 ("Hidden Markov map matching
// through noise and sparseness"), with the polyline's own length between samples in place of the
// great-circle distance between fixes. Rationale and measurements: docs/design/route-matching.md.
#include <clearroute/route_match.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <exception>
#include <limits>
#include <map>
#include <optional>
#include <string>
#include <utility>

namespace clearroute {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr std::uint32_t kNone = std::numeric_limits<std::uint32_t>::max();
/// The most candidates a sample keeps (the nearest): a junction of five two-way roads gives ten.
constexpr std::size_t kMaxCandidatesPerSample = 32;
/// Largest number of grid cells of the index; beyond it the cells grow.
constexpr double kMaxCells = 4.0e6;

double horizontal(const Enu& a, const Enu& b) {
  const double de = b.e - a.e, dn = b.n - a.n;
  return std::sqrt(de * de + dn * dn);
}

std::string fixed(double v, int decimals) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*f", decimals, v);
  return buf;
}

/// "%g": a number of any magnitude, 6 significant digits.
std::string general(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%g", v);
  return buf;
}

/// The error for route point i whose height (ENU u, or WGS84 height) is beyond kMaxRouteHeightM.
Result<MatchedRoute> heightError(std::size_t i, double heightM) {
  return Result<MatchedRoute>::failure("route: point " + std::to_string(i) + ": height " + general(heightM) +
                                       " m beyond +-" + general(kMaxRouteHeightM) + " m");
}

/// "1.23 km" above 1 km, else "230 m".
std::string lengthText(double m) {
  return m >= 1000 ? fixed(m / 1000, 2) + " km" : fixed(m, 0) + " m";
}

/// Distance (metres) from (e, n) to the rectangle; 0 inside.
double outsideBy(const EnuRect& r, double e, double n) {
  const double de = std::max({r.minE - e, 0.0, e - r.maxE});
  const double dn = std::max({r.minN - n, 0.0, n - r.maxN});
  return std::hypot(de, dn);
}

ErrorList validate(const MatchOptions& o) {
  ErrorList e;
  auto positive = [&](double v, const char* name) {
    if (!(v > 0) || !std::isfinite(v)) e.addError(std::string("match options: ") + name + " must be > 0");
  };
  positive(o.toleranceM, "toleranceM");
  positive(o.sampleSpacingM, "sampleSpacingM");
  positive(o.noiseSigmaM, "noiseSigmaM");
  positive(o.lengthBetaM, "lengthBetaM");
  positive(o.gapPointSpacingM, "gapPointSpacingM");
  if (!(o.uTurnPenaltyM >= 0) || !std::isfinite(o.uTurnPenaltyM))
    e.addError("match options: uTurnPenaltyM must be >= 0");
  positive(o.maxLengthM, "maxLengthM");
  if (!(o.vertexSnapM >= 0) || !std::isfinite(o.vertexSnapM)) e.addError("match options: vertexSnapM must be >= 0");
  if (o.maxPoints < 2) e.addError("match options: maxPoints must be >= 2");
  return e;
}

ErrorList checkSize(std::size_t points, const MatchOptions& o) {
  ErrorList e;
  if (points < 2) e.addError("route: " + std::to_string(points) + " point(s); a route needs at least two");
  if (points > o.maxPoints)
    e.addError("route: " + std::to_string(points) + " points; at most " + std::to_string(o.maxPoints) +
               " are accepted");
  return e;
}

/// A point of the densified polyline.
struct Sample {
  double e = 0, n = 0;
  double arcM = 0;  // horizontal length along the polyline from its first point
};

/// One sample's candidate: a position on a directed edge near it.
struct Candidate {
  std::uint32_t edge = 0;
  EdgePosition at;
  double offsetM = 0;    // horizontal length along the edge (travel order) from its start
  double distanceM = 0;  // horizontal distance from the sample
};

/// A leg of the matched route (RouteBuilder::addLeg's arguments) and its horizontal length.
struct Leg {
  std::uint32_t edge;
  EdgePosition from, to;
  double lengthM;
};

/// A maximal stretch of samples matched to the roads.
struct RoadRun {
  std::size_t first = 0, last = 0;  // sample indices
  std::vector<Leg> legs;
  double roadLengthM = 0;
};

/// Appends points every `spacing` metres (horizontal) from gap.back() towards `to` (exclusive),
/// heights unknown.
void resampleTo(std::vector<Enu>& gap, std::vector<std::uint8_t>& known, const Enu& to, double spacing) {
  const Enu from = gap.back();
  const double len = horizontal(from, to);
  const auto pieces = static_cast<int>(std::ceil(len / spacing));
  for (int q = 1; q < pieces; ++q) {
    const double t = static_cast<double>(q) / pieces;
    gap.push_back({from.e + t * (to.e - from.e), from.n + t * (to.n - from.n), std::nan("")});
    known.push_back(0);
  }
}

/// Unknown heights, linear in horizontal distance between the known ones, the nearest known one
/// beyond the last; false when none is known.
bool fillHeights(std::vector<Enu>& p, const std::vector<std::uint8_t>& known) {
  std::vector<double> s(p.size(), 0);
  for (std::size_t k = 1; k < p.size(); ++k) s[k] = s[k - 1] + horizontal(p[k - 1], p[k]);
  std::size_t prev = p.size();  // the last known index so far (p.size(): none)
  for (std::size_t k = 0; k < p.size(); ++k) {
    if (!known[k]) continue;
    if (prev == p.size()) {
      for (std::size_t q = 0; q < k; ++q) p[q].u = p[k].u;
    } else {
      for (std::size_t q = prev + 1; q < k; ++q) {
        const double t = s[k] > s[prev] ? (s[q] - s[prev]) / (s[k] - s[prev]) : 0;
        p[q].u = p[prev].u + t * (p[k].u - p[prev].u);
      }
    }
    prev = k;
  }
  if (prev == p.size()) return p.empty();
  for (std::size_t q = prev + 1; q < p.size(); ++q) p[q].u = p[prev].u;
  return true;
}

}  // namespace

EnuRect tilesetExtent(const TilesetInfo& tileset) {
  EnuRect r{kInf, kInf, -kInf, -kInf};
  for (const TilesetTile& t : tileset.tiles) {
    const auto& b = t.box;  // centre, then three half-axis vectors
    const double he = std::abs(b[3]) + std::abs(b[6]) + std::abs(b[9]);
    const double hn = std::abs(b[4]) + std::abs(b[7]) + std::abs(b[10]);
    r.minE = std::min(r.minE, b[0] - he);
    r.maxE = std::max(r.maxE, b[0] + he);
    r.minN = std::min(r.minN, b[1] - hn);
    r.maxN = std::max(r.maxN, b[1] + hn);
  }
  if (tileset.tiles.empty()) r = EnuRect{};
  return r;
}

RouteMatcher::RouteMatcher(const RoutingGraph& graph, const EnuRect& extent) : graph_(graph), extent_(extent) {
  const RoutingGraph& g = graph_;
  // Geometries: each stored polyline once, with the one or two directed edges over it.
  std::map<std::pair<std::uint32_t, std::uint32_t>, std::uint32_t> byPoints;
  edgeLengthM_.assign(g.edges.size(), 0);
  twin_.assign(g.edges.size(), kNone);
  for (std::uint32_t k = 0; k < g.edges.size(); ++k) {
    const GraphEdge& e = g.edges[k];
    if (e.pointCount < 2 || static_cast<std::size_t>(e.pointOffset) + e.pointCount > g.points.size()) continue;
    const auto [it, added] = byPoints.try_emplace({e.pointOffset, e.pointCount}, geometries_.size());
    if (added) geometries_.push_back(Geometry{e.pointOffset, e.pointCount, {k, 0}, 1});
    Geometry& geo = geometries_[it->second];
    if (!added && geo.edgeCount < 2) geo.edges[geo.edgeCount++] = k;
  }
  cumulativeM_.assign(g.points.size(), 0);
  double lo[2] = {kInf, kInf}, hi[2] = {-kInf, -kInf};
  for (std::uint32_t gi = 0; gi < geometries_.size(); ++gi) {
    const Geometry& geo = geometries_[gi];
    for (std::uint32_t i = 0; i < geo.pointCount; ++i) {
      const std::size_t p = geo.firstPoint + i;
      if (i > 0) {
        cumulativeM_[p] = cumulativeM_[p - 1] + horizontal(g.points[p - 1], g.points[p]);
        segments_.push_back({gi, i - 1});
      }
      lo[0] = std::min(lo[0], g.points[p].e), hi[0] = std::max(hi[0], g.points[p].e);
      lo[1] = std::min(lo[1], g.points[p].n), hi[1] = std::max(hi[1], g.points[p].n);
    }
    for (std::uint32_t c = 0; c < geo.edgeCount; ++c)
      edgeLengthM_[geo.edges[c]] = cumulativeM_[geo.firstPoint + geo.pointCount - 1];
    if (geo.edgeCount == 2 && g.edges[geo.edges[0]].reversed() != g.edges[geo.edges[1]].reversed()) {
      twin_[geo.edges[0]] = geo.edges[1];
      twin_[geo.edges[1]] = geo.edges[0];
    }
  }
  if (segments_.empty()) return;

  // The grid: 100 m cells (a sample's 25 m reach touches at most four), larger for huge extents.
  const double spanE = hi[0] - lo[0], spanN = hi[1] - lo[1];
  cellM_ = std::max(100.0, std::sqrt((spanE + 1) * (spanN + 1) / kMaxCells));
  originE_ = lo[0];
  originN_ = lo[1];
  cellsE_ = static_cast<int>(spanE / cellM_) + 1;
  cellsN_ = static_cast<int>(spanN / cellM_) + 1;
  // The cells a segment passes through, row by row (its east range within each row's band), so a
  // long diagonal segment is not entered in every cell of its bounding box.
  auto forCells = [&](const Segment& s, auto&& visit) {
    const Enu& a = g.points[geometries_[s.geometry].firstPoint + s.index];
    const Enu& b = g.points[geometries_[s.geometry].firstPoint + s.index + 1];
    auto column = [&](double e) { return std::clamp(static_cast<int>((e - originE_) / cellM_), 0, cellsE_ - 1); };
    auto row = [&](double n) { return std::clamp(static_cast<int>((n - originN_) / cellM_), 0, cellsN_ - 1); };
    const double nLo = std::min(a.n, b.n), nHi = std::max(a.n, b.n);
    for (int j = row(nLo); j <= row(nHi); ++j) {
      double e0 = std::min(a.e, b.e), e1 = std::max(a.e, b.e);
      if (nHi > nLo) {  // the segment's east at the band's edges, clipped to the segment
        const double n0 = std::max(nLo, originN_ + j * cellM_), n1 = std::min(nHi, originN_ + (j + 1) * cellM_);
        const double ea = a.e + (n0 - a.n) / (b.n - a.n) * (b.e - a.e);
        const double eb = a.e + (n1 - a.n) / (b.n - a.n) * (b.e - a.e);
        e0 = std::min(ea, eb);
        e1 = std::max(ea, eb);
      }
      for (int i = column(e0); i <= column(e1); ++i) visit(static_cast<std::size_t>(j) * cellsE_ + i);
    }
  };
  // Compressed rows: count, prefix sums, fill.
  const std::size_t cells = static_cast<std::size_t>(cellsE_) * static_cast<std::size_t>(cellsN_);
  cellFirst_.assign(cells + 1, 0);
  for (const Segment& s : segments_) forCells(s, [&](std::size_t c) { ++cellFirst_[c + 1]; });
  for (std::size_t c = 0; c < cells; ++c) cellFirst_[c + 1] += cellFirst_[c];
  cellSegments_.assign(cellFirst_[cells], 0);
  std::vector<std::uint32_t> fill(cellFirst_.begin(), cellFirst_.end() - 1);
  for (std::uint32_t k = 0; k < segments_.size(); ++k)
    forCells(segments_[k], [&](std::size_t c) { cellSegments_[fill[c]++] = k; });
}

/// One call of match(): its workspaces, the candidates, the Viterbi pass and the assembly.
class RouteMatcher::Run {
 public:
  Run(const RouteMatcher& m, const MatchOptions& o)
      : m_(m),
        g_(m.graph_),
        o_(o),
        segmentStamp_(m.segments_.size(), 0),
        dist_(g_.nodes.size(), kInf),
        via_(g_.nodes.size(), kNone) {}

  /// The candidates of the point (e, n) within `radius`, nearest first (at most
  /// kMaxCandidatesPerSample), appended to `out`.
  void candidates(double e, double n, double radius, std::vector<Candidate>& out) {
    const std::size_t begin = out.size();
    if (m_.segments_.empty()) return;
    ++stamp_;
    const int i0 = std::max(0, static_cast<int>(std::floor((e - radius - m_.originE_) / m_.cellM_)));
    const int i1 = std::min(m_.cellsE_ - 1, static_cast<int>(std::floor((e + radius - m_.originE_) / m_.cellM_)));
    const int j0 = std::max(0, static_cast<int>(std::floor((n - radius - m_.originN_) / m_.cellM_)));
    const int j1 = std::min(m_.cellsN_ - 1, static_cast<int>(std::floor((n + radius - m_.originN_) / m_.cellM_)));
    for (int j = j0; j <= j1; ++j)
      for (int i = i0; i <= i1; ++i) {
        const std::size_t c = static_cast<std::size_t>(j) * m_.cellsE_ + i;
        for (std::uint32_t q = m_.cellFirst_[c]; q < m_.cellFirst_[c + 1]; ++q) {
          const std::uint32_t s = m_.cellSegments_[q];
          if (segmentStamp_[s] == stamp_) continue;
          segmentStamp_[s] = stamp_;
          project(m_.segments_[s], e, n, radius, out);
        }
      }
    auto nearer = [](const Candidate& a, const Candidate& b) {
      if (a.distanceM != b.distanceM) return a.distanceM < b.distanceM;
      if (a.edge != b.edge) return a.edge < b.edge;
      if (a.at.k != b.at.k) return a.at.k < b.at.k;
      return a.at.t < b.at.t;
    };
    std::sort(out.begin() + static_cast<std::ptrdiff_t>(begin), out.end(), nearer);
    // One candidate per edge and approach: the nearest, and others only where the edge comes
    // back (a hairpin's other leg), more than `radius` further along it. So a graph point found
    // from both segments beside it, or the neighbouring segments of a bend, count once.
    std::size_t kept = begin;
    for (std::size_t k = begin; k < out.size() && kept - begin < kMaxCandidatesPerSample; ++k) {
      bool near = false;
      for (std::size_t q = begin; q < kept && !near; ++q)
        near = out[q].edge == out[k].edge && std::abs(out[q].offsetM - out[k].offsetM) <= radius;
      if (!near) out[kept++] = out[k];
    }
    out.resize(kept);
  }

  /// Shortest graph paths (horizontal lengths) from node `source`, up to `bound` metres: a bounded
  /// Dijkstra; afterwards dist_[v] and via_[v] (the last edge) are exact for every v with
  /// dist_[v] <= bound, and kInf / kNone elsewhere.
  void search(std::uint32_t source, double bound) {
    for (const std::uint32_t v : touched_) {
      dist_[v] = kInf;
      via_[v] = kNone;
    }
    touched_.clear();
    heap_.clear();
    dist_[source] = 0;
    touched_.push_back(source);
    heap_.push_back({0, source});
    while (!heap_.empty()) {
      std::pop_heap(heap_.begin(), heap_.end(), std::greater<>());
      const auto [d, v] = heap_.back();
      heap_.pop_back();
      if (d > dist_[v]) continue;
      if (d > bound) break;
      for (const std::uint32_t e : g_.outgoing(v)) {
        const std::uint32_t w = g_.edges[e].to;
        const double dw = d + m_.edgeLengthM_[e];
        if (dw < dist_[w] && dw <= bound) {
          if (dist_[w] == kInf) touched_.push_back(w);
          dist_[w] = dw;
          via_[w] = e;
          heap_.push_back({dw, w});
          std::push_heap(heap_.begin(), heap_.end(), std::greater<>());
        }
      }
    }
  }

  /// Matches the samples; returns the runs (before acceptance), each with its legs.
  std::vector<RoadRun> viterbi(const std::vector<Sample>& samples) {
    const std::size_t count = samples.size();
    std::vector<std::uint32_t> first(count + 1, 0);
    std::vector<Candidate> cands;
    for (std::size_t i = 0; i < count; ++i) {
      candidates(samples[i].e, samples[i].n, o_.toleranceM, cands);
      first[i + 1] = static_cast<std::uint32_t>(cands.size());
    }
    std::vector<double> cost(cands.size(), kInf);
    std::vector<std::uint32_t> back(cands.size(), kNone);
    const double maxDeviation = 2 * o_.toleranceM;
    const double backSlack = 2 * o_.noiseSigmaM;
    auto emission = [&](const Candidate& c) {
      const double z = c.distanceM / o_.noiseSigmaM;
      return 0.5 * z * z;
    };

    std::vector<RoadRun> runs;
    auto closeRun = [&](std::size_t start, std::size_t end) {  // [start, end], best candidate at end
      std::uint32_t best = kNone;
      for (std::uint32_t c = first[end]; c < first[end + 1]; ++c)
        if (cost[c] < kInf && (best == kNone || cost[c] < cost[best])) best = c;
      if (best == kNone) return;
      std::vector<std::uint32_t> chain(end - start + 1);
      for (std::size_t i = end + 1; i-- > start;) {
        chain[i - start] = best;
        best = back[best];
      }
      runs.push_back(buildRun(samples, cands, chain, start, backSlack));
    };

    std::size_t runStart = 0;
    bool inRun = false;
    // Per step: the distinct source nodes (ends of the current candidates' edges), their
    // search bounds, and the path lengths to the distinct target nodes (starts of the next ones).
    std::vector<std::uint32_t> sources, targets, sourceOf, targetOf;  // slots per candidate
    std::vector<double> bounds, table;
    std::vector<std::uint32_t> pathFirst, pathLast;  // per (source, target): the path's first and last edges
    for (std::size_t i = 0; i < count; ++i) {
      if (first[i] == first[i + 1]) {  // no road near this sample
        if (inRun) closeRun(runStart, i - 1);
        inRun = false;
        continue;
      }
      if (!inRun) {
        for (std::uint32_t c = first[i]; c < first[i + 1]; ++c) cost[c] = emission(cands[c]);
        runStart = i;
        inRun = true;
        continue;
      }
      const double step = samples[i].arcM - samples[i - 1].arcM;
      sources.clear();
      bounds.clear();
      targets.clear();
      sourceOf.assign(first[i] - first[i - 1], kNone);
      targetOf.assign(first[i + 1] - first[i], kNone);
      for (std::uint32_t a = first[i - 1]; a < first[i]; ++a) {
        const double rest = m_.edgeLengthM_[cands[a].edge] - cands[a].offsetM;
        const double bound = step + maxDeviation - rest;
        if (cost[a] == kInf || bound < 0) continue;
        const std::uint32_t u = g_.edges[cands[a].edge].to;
        const auto slot = static_cast<std::uint32_t>(std::find(sources.begin(), sources.end(), u) - sources.begin());
        if (slot == sources.size()) {
          sources.push_back(u);
          bounds.push_back(bound);
        } else {
          bounds[slot] = std::max(bounds[slot], bound);
        }
        sourceOf[a - first[i - 1]] = slot;
      }
      for (std::uint32_t b = first[i]; b < first[i + 1]; ++b) {
        const std::uint32_t v = g_.edges[cands[b].edge].from;
        const auto slot = static_cast<std::uint32_t>(std::find(targets.begin(), targets.end(), v) - targets.begin());
        if (slot == targets.size()) targets.push_back(v);
        targetOf[b - first[i]] = slot;
      }
      table.assign(sources.size() * targets.size(), kInf);
      pathFirst.assign(table.size(), kNone);
      pathLast.assign(table.size(), kNone);
      for (std::size_t s = 0; s < sources.size(); ++s) {
        search(sources[s], bounds[s]);
        for (std::size_t t = 0; t < targets.size(); ++t) {
          const std::size_t st = s * targets.size() + t;
          table[st] = dist_[targets[t]];
          if (table[st] == kInf) continue;
          pathLast[st] = via_[targets[t]];
          for (std::uint32_t v = targets[t]; v != sources[s] && via_[v] != kNone; v = g_.edges[via_[v]].from)
            pathFirst[st] = via_[v];
        }
      }
      const double uTurnCost = o_.uTurnPenaltyM / o_.lengthBetaM;
      bool any = false;
      for (std::uint32_t b = first[i]; b < first[i + 1]; ++b) {
        const Candidate& cb = cands[b];
        const std::size_t t = targetOf[b - first[i]];
        for (std::uint32_t a = first[i - 1]; a < first[i]; ++a) {
          if (cost[a] == kInf) continue;
          const Candidate& ca = cands[a];
          double road = kInf;
          bool uTurn = false;
          if (ca.edge == cb.edge && cb.offsetM >= ca.offsetM - backSlack) {
            road = std::max(0.0, cb.offsetM - ca.offsetM);
          } else if (const std::uint32_t s = sourceOf[a - first[i - 1]]; s != kNone) {
            const std::size_t st = s * targets.size() + t;
            road = m_.edgeLengthM_[ca.edge] - ca.offsetM + table[st] + cb.offsetM;
            // Back the way it came: at the end of a's edge, or onto b's edge from its far end.
            const std::uint32_t backOfA = m_.twin_[ca.edge], backOfB = m_.twin_[cb.edge];
            uTurn = (backOfA != kNone && (backOfA == cb.edge || backOfA == pathFirst[st])) ||
                    (backOfB != kNone && backOfB == pathLast[st]);
          }
          const double deviation = std::abs(road - step);
          if (!(deviation <= maxDeviation)) continue;
          const double c = cost[a] + deviation / o_.lengthBetaM + (uTurn ? uTurnCost : 0);
          if (c < cost[b]) {
            cost[b] = c;
            back[b] = a;
          }
        }
        if (cost[b] < kInf) {
          cost[b] += emission(cb);
          any = true;
        }
      }
      if (!any) {  // no step possible: the run ends, a new one starts here
        closeRun(runStart, i - 1);
        for (std::uint32_t c = first[i]; c < first[i + 1]; ++c) cost[c] = emission(cands[c]);
        runStart = i;
      }
    }
    if (inRun) closeRun(runStart, count - 1);
    return runs;
  }

  /// The whole match of an ENU polyline; `names`, when given, are the same points in WGS84 for
  /// the messages.
  Result<MatchedRoute> match(std::span<const Enu> polyline, std::span<const Geodetic> names,
                             const HeightFunction& heights) {
    Result<MatchedRoute> result;
    ErrorList& err = result.errors;
    err.merge(validate(o_));
    if (g_.outOffsets.size() != g_.nodes.size() + 1 || g_.pointIds.size() != g_.points.size())
      err.addError("route: the graph has no indexes (it did not come from parseRoutingGraph)");
    else if (m_.segments_.empty())
      err.addError("route: the routing graph has no roads");
    if (err.hasErrors()) return result;
    err.merge(checkSize(polyline.size(), o_));
    if (err.hasErrors()) return result;
    auto describe = [&](std::size_t i) {
      if (i < names.size())
        return "point " + std::to_string(i) + " (" + fixed(names[i].latDeg, 6) + " N, " + fixed(names[i].lonDeg, 6) +
               " E)";
      return "point " + std::to_string(i) + " (east " + fixed(polyline[i].e, 1) + " m, north " +
             fixed(polyline[i].n, 1) + " m)";
    };
    for (std::size_t i = 0; i < polyline.size(); ++i) {
      const Enu& p = polyline[i];
      if (!std::isfinite(p.e) || !std::isfinite(p.n) || std::isinf(p.u))
        return Result<MatchedRoute>::failure("route: point " + std::to_string(i) + " has a non-finite coordinate");
    }
    // The tileset's extent, grown by the tolerance.
    std::size_t outside = 0, firstOutside = 0;
    double nearest = kInf;
    for (std::size_t i = 0; i < polyline.size(); ++i) {
      const double d = outsideBy(m_.extent_, polyline[i].e, polyline[i].n);
      nearest = std::min(nearest, d);
      if (d > o_.toleranceM && outside++ == 0) firstOutside = i;
    }
    if (outside == polyline.size())
      return Result<MatchedRoute>::failure("route: lies entirely outside the tileset's extent (its nearest point is " +
                                           lengthText(nearest) + " away)");
    if (outside > 0)
      return Result<MatchedRoute>::failure(
          "route: " + std::to_string(outside) + " of " + std::to_string(polyline.size()) +
          " points lie outside the tileset's extent (the first, " + describe(firstOutside) + ", by " +
          lengthText(outsideBy(m_.extent_, polyline[firstOutside].e, polyline[firstOutside].n)) +
          "); clip the route to the baked area");
    // After the extent: a point far outside it has a large u from the Earth's curvature alone.
    for (std::size_t i = 0; i < polyline.size(); ++i)
      if (std::abs(polyline[i].u) > kMaxRouteHeightM)
        return heightError(i, polyline[i].u);

    // Distinct consecutive points, their horizontal arc lengths, and the samples.
    std::vector<Enu> points;
    points.reserve(polyline.size());
    for (const Enu& p : polyline)
      if (points.empty() || horizontal(points.back(), p) > 1e-6) points.push_back(p);
    if (points.size() < 2) return Result<MatchedRoute>::failure("route: fewer than two distinct points");
    std::vector<double> arc(points.size(), 0);
    for (std::size_t i = 1; i < points.size(); ++i) arc[i] = arc[i - 1] + horizontal(points[i - 1], points[i]);
    if (arc.back() > o_.maxLengthM)
      return Result<MatchedRoute>::failure("route: " + lengthText(arc.back()) + " long; at most " +
                                           lengthText(o_.maxLengthM) + " are accepted");
    std::vector<Sample> samples;
    for (std::size_t i = 0; i + 1 < points.size(); ++i) {
      const double len = arc[i + 1] - arc[i];
      const auto pieces = static_cast<std::size_t>(std::max(1.0, std::ceil(len / o_.sampleSpacingM)));
      for (std::size_t q = 0; q < pieces; ++q) {
        const double t = static_cast<double>(q) / static_cast<double>(pieces);
        samples.push_back({points[i].e + t * (points[i + 1].e - points[i].e),
                           points[i].n + t * (points[i + 1].n - points[i].n), arc[i] + t * len});
      }
    }
    samples.push_back({points.back().e, points.back().n, arc.back()});

    // Matched runs; those that are not really along a road (a polyline crossing one) dropped.
    std::vector<RoadRun> runs = viterbi(samples);
    std::erase_if(runs, [&](const RoadRun& r) {
      const double span = samples[r.last].arcM - samples[r.first].arcM;
      const bool whole = r.first == 0 && r.last + 1 == samples.size();
      return r.legs.empty() || (!whole && span < o_.toleranceM) ||
             std::abs(r.roadLengthM - span) > std::max(2 * o_.noiseSigmaM, 0.25 * span);
    });

    // The route: runs on the roads, the polyline's own points between them.
    RouteBuilder builder(g_);
    std::vector<UnmatchedStretch> gaps;
    double prevArc = -1;  // arc length of the previous run's last sample (-1: none yet)
    auto addGap = [&](const std::optional<Enu>& next, double nextArc) -> bool {
      const bool havePrev = !builder.empty();
      std::vector<Enu> gap;  // the bounding road points (known heights), then the free ones
      std::vector<std::uint8_t> known;
      if (havePrev) {
        gap.push_back(builder.lastPoint());
        known.push_back(1);
      }
      const std::size_t firstFree = gap.size();
      for (std::size_t i = 0; i < points.size(); ++i)
        if (arc[i] > prevArc && arc[i] < nextArc) {
          if (heights && !gap.empty()) resampleTo(gap, known, points[i], o_.gapPointSpacingM);
          gap.push_back(points[i]);
          known.push_back(0);
        }
      if (next) {
        if (heights && !gap.empty()) resampleTo(gap, known, *next, o_.gapPointSpacingM);
        gap.push_back(*next);
        known.push_back(1);
      }
      const std::size_t endFree = gap.size() - (next ? 1 : 0);
      if (endFree == firstFree && !next) return true;  // the route ends where the last run does
      for (std::size_t k = firstFree; k < endFree; ++k) {
        const double h = heights ? heights(gap[k].e, gap[k].n) : std::nan("");
        if (std::isfinite(h)) {
          gap[k].u = h;
          known[k] = 1;
        } else if (std::isfinite(gap[k].u)) {
          known[k] = 1;
        }
      }
      if (!fillHeights(gap, known)) return false;
      UnmatchedStretch stretch;
      stretch.firstPoint = static_cast<std::uint32_t>(havePrev ? builder.pointCount() - 1 : 0);
      for (std::size_t k = firstFree; k < endFree; ++k) builder.addFreePoint(gap[k]);
      stretch.lastPoint = static_cast<std::uint32_t>(next ? builder.pointCount() : builder.pointCount() - 1);
      gaps.push_back(stretch);
      return true;
    };
    for (const RoadRun& run : runs) {
      const double startArc = samples[run.first].arcM;
      if (!builder.empty() || run.first > 0) {
        const Leg& firstLeg = run.legs.front();
        if (!addGap(pointAt(g_, firstLeg.edge, firstLeg.from), startArc)) break;
      }
      for (const Leg& leg : run.legs) builder.addLeg(leg.edge, leg.from, leg.to);
      prevArc = samples[run.last].arcM;
    }
    if (!addGap(std::nullopt, kInf))
      return Result<MatchedRoute>::failure("route: no heights: no baked road within " + fixed(o_.toleranceM, 0) +
                                           " m, no heights in the polyline and no height function");

    MatchedRoute matched;
    matched.route = builder.finish();
    const Route& route = matched.route;
    // The horizontal length was checked above; heights that climb and drop from point to point
    // can still make the 3D length (Route::distanceM, what the view counts in) absurd.
    if (!(route.lengthM <= 2 * o_.maxLengthM))
      return Result<MatchedRoute>::failure("route: " + general(route.lengthM) + " m long in 3D (its heights); at most " +
                                           lengthText(2 * o_.maxLengthM) + " are accepted");
    for (UnmatchedStretch& s : gaps) {
      s.fromM = route.distanceM[s.firstPoint];
      s.toM = route.distanceM[s.lastPoint];
      s.lengthM = s.toM - s.fromM;
      if (!(s.lengthM > 0)) continue;
      err.addWarning("route: no baked road within " + fixed(o_.toleranceM, 0) + " m from " + fixed(s.fromM / 1000, 2) +
                     " km to " + fixed(s.toM / 1000, 2) + " km along the route (" + lengthText(s.lengthM) +
                     "); the route follows the given polyline there");
      matched.unmatched.push_back(s);
    }
    result.value = std::move(matched);
    return result;
  }

  /// The nearest road's height within the tolerance of (e, n), or NaN.
  double roadHeight(double e, double n) {
    std::vector<Candidate> near;
    candidates(e, n, o_.toleranceM, near);
    if (near.empty()) return std::nan("");
    return pointAt(g_, near.front().edge, near.front().at).u;
  }

 private:
  /// Candidates of the directed edges over one stored segment, if it passes within `radius`.
  void project(const Segment& s, double e, double n, double radius, std::vector<Candidate>& out) const {
    const Geometry& geo = m_.geometries_[s.geometry];
    const std::size_t p = geo.firstPoint + s.index;
    const Enu& a = g_.points[p];
    const Enu& b = g_.points[p + 1];
    const double de = b.e - a.e, dn = b.n - a.n;
    const double len2 = de * de + dn * dn;
    double t = len2 > 0 ? ((e - a.e) * de + (n - a.n) * dn) / len2 : 0;
    t = std::clamp(t, 0.0, 1.0);
    const double fe = a.e + t * de - e, fn = a.n + t * dn - n;
    const double d2 = fe * fe + fn * fn;
    if (!(d2 <= radius * radius)) return;
    const double d = std::sqrt(d2);
    const double segLen = std::sqrt(len2);
    for (std::uint32_t c = 0; c < geo.edgeCount; ++c) {
      const std::uint32_t edge = geo.edges[c];
      const bool reversed = g_.edges[edge].reversed();
      // Travel order: a reversed edge runs the stored segment backwards.
      EdgePosition at{reversed ? geo.pointCount - 2 - s.index : s.index, reversed ? 1 - t : t};
      if (at.t * segLen <= o_.vertexSnapM) {
        at.t = 0;
      } else if ((1 - at.t) * segLen <= o_.vertexSnapM) {
        at = {at.k + 1, 0};
      }
      out.push_back({edge, at, offsetOf(edge, at), d});
    }
  }

  /// Horizontal length along the directed edge from its start to `at`.
  [[nodiscard]] double offsetOf(std::uint32_t edge, EdgePosition at) const {
    const GraphEdge& e = g_.edges[edge];
    const std::size_t firstPoint = e.pointOffset;
    auto along = [&](std::uint32_t k) {  // travel-order point k
      const std::size_t stored = g_.edgePointIndex(e, k);
      const double fromStart = m_.cumulativeM_[stored] - m_.cumulativeM_[firstPoint];
      return e.reversed() ? m_.edgeLengthM_[edge] - fromStart : fromStart;
    };
    const double base = along(at.k);
    if (at.t == 0 || at.k + 1 >= e.pointCount) return base;
    return base + at.t * (along(at.k + 1) - base);
  }

  /// The legs of a run from its chain of candidates (one per sample, from sample `start` on), by
  /// the steps the Viterbi pass took: along one edge, or to its end, along the shortest path and
  /// into the next edge. The run's leading and trailing samples that do not move along the road
  /// (past a dead end, or off its side) are left to the gaps beside it.
  RoadRun buildRun(const std::vector<Sample>& samples, const std::vector<Candidate>& cands,
                   const std::vector<std::uint32_t>& chain, std::size_t start, double backSlack) {
    RoadRun run;
    run.first = run.last = start;
    bool moved = false;
    const Candidate* prev = &cands[chain[0]];
    std::uint32_t legEdge = prev->edge;
    EdgePosition legFrom = prev->at, legTo = prev->at;
    double legFromM = prev->offsetM, legToM = prev->offsetM;
    auto flush = [&]() {
      if (legTo.k > legFrom.k || (legTo.k == legFrom.k && legTo.t > legFrom.t)) {
        run.legs.push_back({legEdge, legFrom, legTo, legToM - legFromM});
        run.roadLengthM += legToM - legFromM;
      }
    };
    for (std::size_t q = 1; q < chain.size(); ++q) {
      const Candidate& next = cands[chain[q]];
      const std::size_t sample = start + q;
      const bool sameEdge = next.edge == prev->edge && next.offsetM >= prev->offsetM - backSlack;
      prev = &next;
      double progress = 0;
      if (sameEdge) {
        if (next.offsetM <= legToM) continue;  // no progress (the road never runs backwards)
        progress = next.offsetM - legToM;
        legTo = next.at;
        legToM = next.offsetM;
      } else {
        // To the edge's end, along the shortest path, into the next edge from its start.
        const GraphEdge& edge = g_.edges[legEdge];
        progress = m_.edgeLengthM_[legEdge] - legToM + next.offsetM;
        legTo = {edge.pointCount - 1, 0};
        legToM = m_.edgeLengthM_[legEdge];
        flush();
        search(edge.to, samples[sample].arcM - samples[sample - 1].arcM + 2 * o_.toleranceM);
        std::vector<std::uint32_t> path;
        for (std::uint32_t v = g_.edges[next.edge].from; v != edge.to && via_[v] != kNone; v = g_.edges[via_[v]].from)
          path.push_back(via_[v]);
        for (auto it = path.rbegin(); it != path.rend(); ++it) {
          const GraphEdge& pe = g_.edges[*it];
          run.legs.push_back({*it, EdgePosition{0, 0}, EdgePosition{pe.pointCount - 1, 0}, m_.edgeLengthM_[*it]});
          run.roadLengthM += m_.edgeLengthM_[*it];
          progress += m_.edgeLengthM_[*it];
        }
        legEdge = next.edge;
        legFrom = {0, 0};
        legFromM = 0;
        legTo = next.at;
        legToM = next.offsetM;
      }
      if (!(progress > 0)) continue;
      if (!moved) run.first = sample - 1;
      moved = true;
      run.last = sample;
    }
    flush();
    return run;
  }

  const RouteMatcher& m_;
  const RoutingGraph& g_;
  const MatchOptions& o_;
  std::vector<std::uint32_t> segmentStamp_;
  std::uint32_t stamp_ = 0;
  std::vector<double> dist_;
  std::vector<std::uint32_t> via_;
  std::vector<std::uint32_t> touched_;
  std::vector<std::pair<double, std::uint32_t>> heap_;
};

Result<MatchedRoute> RouteMatcher::match(std::span<const Enu> polyline, const MatchOptions& options,
                                         const HeightFunction& heights) const {
  try {
    Run run(*this, options);
    return run.match(polyline, {}, heights);
  } catch (const std::exception& e) {
    return Result<MatchedRoute>::failure(std::string("route: ") + e.what());
  }
}

Result<MatchedRoute> RouteMatcher::match(std::span<const Geodetic> polyline, const LocalFrame& frame,
                                         const MatchOptions& options, const HeightFunction& heights) const {
  try {
    Result<MatchedRoute> bad;
    bad.errors = validate(options);
    if (!bad.errors.hasErrors()) bad.errors.merge(checkSize(polyline.size(), options));
    if (bad.errors.hasErrors()) return bad;
    Run run(*this, options);
    std::vector<Enu> enu(polyline.size());
    for (std::size_t i = 0; i < polyline.size(); ++i) {
      const Geodetic& p = polyline[i];
      if (!std::isfinite(p.latDeg) || !std::isfinite(p.lonDeg) || std::isinf(p.heightM))
        return Result<MatchedRoute>::failure("route: point " + std::to_string(i) + " has a non-finite coordinate");
      if (std::abs(p.heightM) > kMaxRouteHeightM)
        return heightError(i, p.heightM);
      if (std::abs(p.latDeg) > 90)
        return Result<MatchedRoute>::failure("route: point " + std::to_string(i) + ": latitude " + fixed(p.latDeg, 6) +
                                             " outside [-90, 90]");
      if (std::abs(p.lonDeg) > 180)
        return Result<MatchedRoute>::failure("route: point " + std::to_string(i) + ": longitude " + fixed(p.lonDeg, 6) +
                                             " outside [-180, 180]");
      if (std::isfinite(p.heightM)) {
        enu[i] = frame.toEnu(p);
        continue;
      }
      // No height: place it at the terrain's (or the road's) height, so its east/north are those
      // of the ground point and do not lean with the frame's tilt away from the origin.
      const Enu flat = frame.toEnu(Geodetic{p.latDeg, p.lonDeg, frame.origin().heightM});
      double h = heights ? heights(flat.e, flat.n) : std::nan("");
      if (!std::isfinite(h)) h = run.roadHeight(flat.e, flat.n);
      enu[i] = std::isfinite(h) ? frame.toEnu(Geodetic{p.latDeg, p.lonDeg, h}) : flat;
      enu[i].u = std::nan("");
    }
    return run.match(enu, polyline, heights);
  } catch (const std::exception& e) {
    return Result<MatchedRoute>::failure(std::string("route: ") + e.what());
  }
}

namespace {

Result<SnappedPoint> snap(const RoutingGraph& graph, const Enu& p, const std::string& what, const SnapOptions& o) {
  if (!std::isfinite(p.e) || !std::isfinite(p.n))
    return Result<SnappedPoint>::failure("snap: " + what + " has a non-finite coordinate");
  if (!(o.maxDistanceM >= 0)) return Result<SnappedPoint>::failure("snap: maxDistanceM must be >= 0");
  std::size_t best = graph.points.size();
  double bestD = kInf;
  if (graph.pointIds.size() == graph.points.size())
    for (std::size_t k = 0; k < graph.points.size(); ++k) {
      if (graph.pointIds[k] == 0) continue;  // a mesh crossing: no node
      const double d = horizontal(graph.points[k], p);
      if (d < bestD) {
        bestD = d;
        best = k;
      }
    }
  if (best == graph.points.size()) return Result<SnappedPoint>::failure("snap: the routing graph has no road nodes");
  if (bestD > o.maxDistanceM)
    return Result<SnappedPoint>::failure("snap: " + what + " is " + lengthText(bestD) +
                                         " from the nearest road node (node " + std::to_string(graph.pointIds[best]) +
                                         "; the limit is " + lengthText(o.maxDistanceM) + ")");
  Result<SnappedPoint> r;
  r.value = SnappedPoint{graph.pointIds[best], graph.points[best], bestD};
  return r;
}

}  // namespace

Result<SnappedPoint> snapToRoadNode(const RoutingGraph& graph, const Enu& p, const SnapOptions& options) {
  return snap(graph, p, "the point (east " + fixed(p.e, 1) + " m, north " + fixed(p.n, 1) + " m)", options);
}

Result<SnappedPoint> snapToRoadNode(const RoutingGraph& graph, const LocalFrame& frame, const Geodetic& p,
                                    const SnapOptions& options) {
  const std::string what = fixed(p.latDeg, 6) + "," + fixed(p.lonDeg, 6);
  if (!std::isfinite(p.latDeg) || !std::isfinite(p.lonDeg))
    return Result<SnappedPoint>::failure("snap: the point has a non-finite coordinate");
  if (std::abs(p.latDeg) > 90) return Result<SnappedPoint>::failure("snap: " + what + ": latitude outside [-90, 90]");
  if (std::abs(p.lonDeg) > 180)
    return Result<SnappedPoint>::failure("snap: " + what + ": longitude outside [-180, 180]");
  if (std::isfinite(p.heightM)) return snap(graph, frame.toEnu(p), what + " (lat,lon)", options);
  // No height: once at the frame origin's, then again at the height of the node found, so the
  // point's east/north are those of the ground point (they lean with the frame's tilt otherwise).
  auto first =
      snap(graph, frame.toEnu(Geodetic{p.latDeg, p.lonDeg, frame.origin().heightM}), what + " (lat,lon)", options);
  if (!first.ok()) return first;
  return snap(graph, frame.toEnu(Geodetic{p.latDeg, p.lonDeg, first.value->position.u}), what + " (lat,lon)", options);
}

}  // namespace clearroute
