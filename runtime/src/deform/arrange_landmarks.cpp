// clearroute deform: the 2D landmark arrangement of Takahashi et al. 2006, Sec. 5 (arrange_landmarks.h).
//
// Outline (top to bottom in arrangeLandmarks):
//   1. validate; triangulate the q_i with the road edges as constraints (cdt.h);
//   2. flat lists over the CDT vertices: members, neighbours with rest lengths, incident
//      triangles, side checks (who is "nearby": arrange_landmarks.h, SideCheck);
//   3. step one (Sec. 5.2): relax the road landmarks, the terrain landmarks at their initial t;
//   4. step two: relax the terrain landmarks with the roads fixed; then make the arrangement valid:
//      the paper's sampling of t, then the fallback (pull-back) for what sampling cannot fix, then
//      the checked approach and relaxation that win back what the pull-back took;
//   5. verify with the public counters (a last resort resets to t = 0) and report.
//
// Departures from the paper and choices it leaves open:
// - Sign of the first force term. The paper writes ka * sum_j ((|r_i - r_j| - |q_i - q_j|) /
//   |r_i - r_j|) (r_i - r_j) and calls it a spring that "retains the distance". Taken literally it
//   pushes r_i away from r_j when the pair is stretched, which is anti-restoring. We use
//   (r_j - r_i) instead: a stretched spring pulls the pair together, a compressed one pushes it
//   apart, and the force vanishes at the q distance, which is what the text describes.
// - The step. Each landmark moves along its own q-p line (Sec. 5.2), so only the force's
//   component along d_i = p_i - q_i acts: dt_i = stepScale * (F_i . d_i) / (k_i |d_i|^2), with
//   k_i = kb + n_i ka + kc the stiffness of the springs on i (n_i neighbours). That is a Gauss-Seidel
//   sweep on the linearised springs: with ka = kc = 0 the landmark reaches p_i in one step, and the
//   sweep is stable for any neighbour count. The fixed point is the paper's equilibrium. Sweeps
//   revisit only landmarks whose neighbourhood moved (O(N * iterations) at worst, much less once
//   most of the screen has settled).
// - Validity in step two. The paper checks the terrain landmarks' sides right after step one,
//   restores violations by sampling t and then relaxes; nothing there stops the relaxation from
//   undoing the restoration, or from folding triangles. Here:
//   a. the terrain relaxes freely first (paper forces, roads fixed): the "relaxed" t;
//   b. every terrain landmark of a violated triangle or side check takes the valid sample of t
//      nearest its relaxed t, if there is one (the paper's sampling; valid means every triangle
//      and side check around it holds);
//   c. the fallback: the landmarks of what is still violated go back to t = 0 (the terrain ones,
//      the road ones only where no terrain landmark is left to move), and around them the
//      terrain's t fades back to the relaxed value over fallbackRings rings of neighbours;
//      repeated with a larger core while anything is violated. t = 0 everywhere is the q
//      arrangement, valid relative to itself, and every violated element has a landmark with
//      t != 0 outside the core, so the core grows each round: it ends, valid;
//   d. the checked approach: the pulled-back landmarks move back towards their relaxed t, each
//      move tested first (a move that would fold a triangle or cross a nearby road edge is halved
//      up to maxBacktracks times, else dropped for that sweep);
//   e. the checked relaxation (paper forces, roads fixed, every move tested the same way) of the
//      terrain landmarks left short of their relaxed t and their neighbours.
//   From c on the state is valid everywhere, and each tested move only changes triangles and
//   side checks it tested, so the result is valid by construction; the counters verify it.
// - Initial t: 0 for every landmark (the paper starts from the CDT of q), or the caller's warm
//   start.
// - Duplicate q (equal pixels): the CDT makes one vertex of them. The landmarks on one vertex move
//   together with one t (each along its own q-p line, so with equal p they stay equal). The
//   vertex is a road vertex if any member is a road landmark, and its forces use the p of its
//   representative (the first road member, else the first member).
// - Steiner vertices (crossing road edges): they are not landmarks. They stay out of the
//   neighbour graph and the triangles returned (a triangle touching one is not checked for
//   fold-over); instead each road edge is also a neighbour pair of its two end landmarks, so the
//   split sub-edges' ends stay connected. They do count for "nearby" (arrange_landmarks.h, SideCheck).
#include "deform/arrange_landmarks.h"

#include "deform/arrangement_input.h"
#include "deform/cdt.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <string>
#include <utility>

namespace clearroute::detail {
namespace {

using detail::CdtPoint;

int orient(ScreenXY a, ScreenXY b, ScreenXY c) {
  return detail::orientationSign(CdtPoint{a.x, a.y}, CdtPoint{b.x, b.y}, CdtPoint{c.x, c.y});
}

ScreenXY along(ScreenXY q, ScreenXY d, double t) { return {q.x + t * d.x, q.y + t * d.y}; }

double msSince(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
}

/// Flat adjacency lists (compressed rows): the items of row v are items[start[v] .. start[v + 1]).
struct FlatLists {
  std::vector<std::uint32_t> start;
  std::vector<std::uint32_t> items;

  [[nodiscard]] std::span<const std::uint32_t> row(std::uint32_t v) const {
    return {items.data() + start[v], items.data() + start[v + 1]};
  }
};

/// Rows from (row, item) pairs, items in the order given.
FlatLists buildLists(std::uint32_t rows, const std::vector<std::pair<std::uint32_t, std::uint32_t>>& entries) {
  FlatLists lists;
  lists.start.assign(rows + 1, 0);
  for (const auto& e : entries) ++lists.start[e.first + 1];
  for (std::uint32_t v = 0; v < rows; ++v) lists.start[v + 1] += lists.start[v];
  lists.items.resize(entries.size());
  std::vector<std::uint32_t> fill(lists.start.begin(), lists.start.end() - 1);
  for (const auto& e : entries) lists.items[fill[e.first]++] = e.second;
  return lists;
}

/// Everything the relaxation reads, fixed for the frame. "Vertex" is a CDT vertex holding
/// landmarks (Steiner vertices excluded); "landmark" is an input index.
struct Problem {
  // per landmark
  std::vector<std::uint32_t> vertexOf;
  std::vector<ScreenXY> lq, ld;  // q_i and d_i = p_i - q_i
  // per vertex
  std::uint32_t vertexCount = 0;
  std::vector<std::uint32_t> rep; // the representative landmark: the first road member, else the first
  std::vector<ScreenXY> q, d, p;  // of the representative
  std::vector<double> dd;         // |d|^2
  std::vector<std::uint8_t> isRoad, movable;
  FlatLists members;
  FlatLists neighbours;
  std::vector<double> restLength;  // parallel to neighbours.items: |q_v - q_j|
  std::vector<std::array<std::uint32_t, 3>> triangles;  // vertex ids
  std::vector<int> triangleSign;                        // orientation in q
  std::vector<std::uint8_t> triangleRoadOnly;
  FlatLists incidentTriangles;
  // side checks (landmark level), grouped by the terrain landmark's vertex
  std::vector<RoadEdge> roadEdges;
  std::vector<SideCheck> checks;
  std::vector<int> checkSign;  // side in q
  FlatLists checksOfVertex;   // checks whose terrain landmark is on the vertex
  FlatLists checksOfEndpoint; // checks whose road edge ends on the vertex
};

/// The moving state: t and r per vertex.
struct State {
  std::vector<double> t;
  std::vector<ScreenXY> r;
};

ScreenXY landmarkR(const Problem& pb, const State& s, std::uint32_t i) {
  return along(pb.lq[i], pb.ld[i], s.t[pb.vertexOf[i]]);
}

bool sideHolds(const Problem& pb, const State& s, std::uint32_t check, ScreenXY ri) {
  const RoadEdge& e = pb.roadEdges[pb.checks[check].roadEdge];
  return orient(landmarkR(pb, s, e[0]), landmarkR(pb, s, e[1]), ri) == pb.checkSign[check];
}

/// Whether vertex v placed at rv keeps every triangle incident to it oriented as in q.
bool trianglesHold(const Problem& pb, const State& s, std::uint32_t v, ScreenXY rv) {
  for (const std::uint32_t k : pb.incidentTriangles.row(v)) {
    const auto& tri = pb.triangles[k];
    const ScreenXY a = tri[0] == v ? rv : s.r[tri[0]];
    const ScreenXY b = tri[1] == v ? rv : s.r[tri[1]];
    const ScreenXY c = tri[2] == v ? rv : s.r[tri[2]];
    if (orient(a, b, c) != pb.triangleSign[k]) return false;
  }
  return true;
}

/// Would vertex v (a terrain vertex) at parameter tv keep its incident triangles unfolded and its
/// terrain landmarks on their sides? The rest of the state is as is.
bool moveIsValid(const Problem& pb, const State& s, std::uint32_t v, double tv) {
  const ScreenXY rv = along(pb.q[v], pb.d[v], tv);
  if (!trianglesHold(pb, s, v, rv)) return false;
  for (const std::uint32_t c : pb.checksOfVertex.row(v)) {
    const std::uint32_t i = pb.checks[c].landmark;
    if (!sideHolds(pb, s, c, along(pb.lq[i], pb.ld[i], tv))) return false;
  }
  return true;
}

void setT(const Problem& pb, State& s, std::uint32_t v, double tv) {
  s.t[v] = tv;
  s.r[v] = along(pb.q[v], pb.d[v], tv);
}

/// The Sec. 5.2 force on vertex v, projected on its line, as a change of t (see the file comment).
double tStep(const Problem& pb, const State& s, std::uint32_t v, const ArrangeOptions& o) {
  const ScreenXY rv = s.r[v];
  double fx = o.kb * (pb.p[v].x - rv.x), fy = o.kb * (pb.p[v].y - rv.y);
  const auto nbrs = pb.neighbours.row(v);
  const double* rest = pb.restLength.data() + pb.neighbours.start[v];
  double mx = 0, my = 0;
  for (std::size_t k = 0; k < nbrs.size(); ++k) {
    const ScreenXY rj = s.r[nbrs[k]];
    const double dx = rj.x - rv.x, dy = rj.y - rv.y;
    mx += rj.x;
    my += rj.y;
    const double len = std::sqrt(dx * dx + dy * dy);
    if (len <= 0) continue;  // coincident: the spring has no direction
    // Restoring sign (file comment): stretched (len > rest) pulls v towards j.
    const double f = o.ka * (len - rest[k]) / len;
    fx += f * dx;
    fy += f * dy;
  }
  double stiffness = o.kb;
  if (!nbrs.empty()) {
    const double n = static_cast<double>(nbrs.size());
    fx += o.kc * (mx / n - rv.x);
    fy += o.kc * (my / n - rv.y);
    stiffness += o.ka * n + o.kc;
  }
  if (stiffness <= 0) return 0;
  return o.stepScale * (fx * pb.d[v].x + fy * pb.d[v].y) / (stiffness * pb.dd[v]);
}

/// Gauss-Seidel sweeps over the vertices in `active` (all of kind `kind`), each moved by its force
/// (tStep) within the t range. Only vertices whose neighbourhood changed are swept again: a vertex
/// moving more than the tolerance puts itself and its neighbours of the same kind on the next
/// sweep, so settled regions cost nothing. With `checked`, every move is validated (moveIsValid)
/// and halved up to maxBacktracks times, else dropped for the sweep. Returns the sweeps used.
int relax(const Problem& pb, State& s, std::vector<std::uint32_t> active, std::uint8_t roadKind, bool checked,
          int maxIterations, const ArrangeOptions& o) {
  const double lo = -o.delta, hi = 1 + o.delta;
  std::vector<std::uint8_t> listed(pb.vertexCount, 0);
  bool anyListed = false;
  auto list = [&](std::uint32_t v) {
    if (pb.movable[v] && pb.isRoad[v] == roadKind) {
      listed[v] = 1;
      anyListed = true;
    }
  };
  int used = 0;
  while (!active.empty() && used < maxIterations) {
    ++used;
    anyListed = false;
    for (const std::uint32_t v : active) {
      const double target = std::clamp(s.t[v] + tStep(pb, s, v, o), lo, hi);
      double dt = target - s.t[v];
      if (checked) {
        int b = 0;
        while (dt != 0 && !moveIsValid(pb, s, v, s.t[v] + dt)) dt = ++b <= o.maxBacktracks ? 0.5 * dt : 0.0;
      }
      if (dt == 0) continue;
      setT(pb, s, v, s.t[v] + dt);
      if (std::fabs(dt) * std::sqrt(pb.dd[v]) > o.tolerancePx) {
        list(v);
        for (const std::uint32_t j : pb.neighbours.row(v)) list(j);
      }
    }
    // Next sweep in vertex order (the CDT numbered the vertices along a space-filling curve).
    active.clear();
    if (anyListed) {
      for (std::uint32_t v = 0; v < pb.vertexCount; ++v) {
        if (listed[v]) active.push_back(v);
        listed[v] = 0;
      }
    }
  }
  return used;
}

/// Step two's restoration (Sec. 5.2, "we find an internal ratio t_i that satisfies the condition by
/// sampling the range"): the valid sample of t nearest `target`, if any. Samples are evenly spaced
/// over [-delta, 1 + delta], end points included.
bool sampleNearest(const Problem& pb, const State& s, std::uint32_t v, double target, const ArrangeOptions& o,
                   double& found) {
  const double lo = -o.delta, width = 1 + 2 * o.delta;
  const int last = o.sideSamples - 1;
  // Visit the samples outwards from the one nearest the target.
  const int nearest = std::clamp(static_cast<int>(std::lround((target - lo) / width * last)), 0, last);
  for (int step = 0; step <= last; ++step) {
    for (const int k : {nearest - step, nearest + step}) {
      if (k < 0 || k > last || (step == 0 && k != nearest)) continue;
      const double tk = lo + width * k / last;
      if (moveIsValid(pb, s, v, tk)) {
        found = tk;
        return true;
      }
      if (step == 0) break;
    }
  }
  return false;
}

/// Would vertex v (road or terrain) at parameter tv keep every triangle and side check it takes
/// part in valid? The general form of moveIsValid, for the approach where roads move too.
bool vertexMoveIsValid(const Problem& pb, const State& s, std::uint32_t v, double tv) {
  if (!pb.isRoad[v]) return moveIsValid(pb, s, v, tv);
  const ScreenXY rv = along(pb.q[v], pb.d[v], tv);
  if (!trianglesHold(pb, s, v, rv)) return false;
  auto rWith = [&](std::uint32_t i) {
    return along(pb.lq[i], pb.ld[i], pb.vertexOf[i] == v ? tv : s.t[pb.vertexOf[i]]);
  };
  for (const FlatLists* lists : {&pb.checksOfVertex, &pb.checksOfEndpoint}) {
    for (const std::uint32_t c : lists->row(v)) {
      const RoadEdge& e = pb.roadEdges[pb.checks[c].roadEdge];
      if (orient(rWith(e[0]), rWith(e[1]), rWith(pb.checks[c].landmark)) != pb.checkSign[c]) return false;
    }
  }
  return true;
}

/// The approach (file comment, d): from a valid state, sweep the vertices in `active` towards
/// their target t. A move is taken only if it keeps every triangle and side check around the
/// vertex valid; otherwise it is halved up to maxBacktracks times, else dropped for the sweep. A
/// vertex that moved more than the tolerance puts itself and its neighbours that have not arrived
/// on the next sweep. Returns the sweeps used.
int approach(const Problem& pb, State& s, const std::vector<double>& target, std::vector<std::uint32_t> active,
             const ArrangeOptions& o) {
  const double tolT = 1e-12;
  std::vector<std::uint8_t> listed(pb.vertexCount, 0);
  int used = 0;
  while (!active.empty() && used < o.maxApproachSweeps) {
    ++used;
    bool any = false;
    for (const std::uint32_t v : active) {
      double dt = target[v] - s.t[v];
      int b = 0;
      while (dt != 0 && !vertexMoveIsValid(pb, s, v, s.t[v] + dt)) dt = ++b <= o.maxBacktracks ? 0.5 * dt : 0.0;
      if (dt == 0) continue;
      setT(pb, s, v, s.t[v] + dt);
      if (std::fabs(dt) * std::sqrt(pb.dd[v]) > o.tolerancePx) {
        any = true;
        for (const std::uint32_t j : pb.neighbours.row(v)) listed[j] = 1;
        listed[v] = 1;
      }
    }
    active.clear();
    if (!any) break;
    for (std::uint32_t v = 0; v < pb.vertexCount; ++v) {
      if (listed[v] && pb.movable[v] && std::fabs(target[v] - s.t[v]) > tolT) active.push_back(v);
      listed[v] = 0;
    }
  }
  return used;
}

/// Elements are the triangles [0, T) and the side checks [T, T + C).
bool elementValid(const Problem& pb, const State& s, std::uint32_t e) {
  const auto triangleCount = static_cast<std::uint32_t>(pb.triangles.size());
  if (e < triangleCount) {
    const auto& tri = pb.triangles[e];
    return orient(s.r[tri[0]], s.r[tri[1]], s.r[tri[2]]) == pb.triangleSign[e];
  }
  const std::uint32_t c = e - triangleCount;
  return sideHolds(pb, s, c, landmarkR(pb, s, pb.checks[c].landmark));
}

std::array<std::uint32_t, 3> elementVertices(const Problem& pb, std::uint32_t e) {
  const auto triangleCount = static_cast<std::uint32_t>(pb.triangles.size());
  if (e < triangleCount) return pb.triangles[e];
  const SideCheck& c = pb.checks[e - triangleCount];
  const RoadEdge& edge = pb.roadEdges[c.roadEdge];
  return {pb.vertexOf[c.landmark], pb.vertexOf[edge[0]], pb.vertexOf[edge[1]]};
}

std::vector<std::uint32_t> violatedElements(const Problem& pb, const State& s) {
  std::vector<std::uint32_t> violated;
  const auto count = static_cast<std::uint32_t>(pb.triangles.size() + pb.checks.size());
  for (std::uint32_t e = 0; e < count; ++e) {
    if (!elementValid(pb, s, e)) violated.push_back(e);
  }
  return violated;
}

/// Sec. 5.2's restoration after the relaxation: every terrain vertex of a violated element takes
/// the valid sample of t nearest its relaxed t, valid meaning every triangle and side check around
/// it holds with its neighbours where they are. Marks the vertices that moved.
void restoreBySampling(const Problem& pb, State& s, const ArrangeOptions& o, std::vector<std::uint8_t>& sampled) {
  for (const std::uint32_t e : violatedElements(pb, s)) {
    if (elementValid(pb, s, e)) continue;  // fixed by an earlier sample
    for (const std::uint32_t v : elementVertices(pb, e)) {
      if (pb.isRoad[v] || !pb.movable[v] || sampled[v]) continue;
      double tv = 0;
      if (sampleNearest(pb, s, v, s.t[v], o, tv)) {
        setT(pb, s, v, tv);
        sampled[v] = 1;
        break;
      }
    }
  }
}

/// The fallback (file comment, c): the landmarks of the elements still violated form a core pulled
/// back to q (t = 0): their terrain landmarks, or their road landmarks where no terrain landmark
/// can move back. Around the core the terrain's t fades back to the current value over `rings`
/// rings of CDT neighbours (t = current * ring / (rings + 1)), so that the pulled-back patch does
/// not fold its surroundings. Repeated with the core grown while any element is violated. Every
/// violated element has a landmark with t != 0, which is not in the core yet, so the core grows
/// each round, and a core of everything is the q arrangement: it ends, valid. Returns the
/// movable vertices of the core and the fade (to be moved back), marks the core.
std::vector<std::uint32_t> pullBack(const Problem& pb, State& s, int rings, std::vector<std::uint8_t>& core) {
  std::vector<std::uint32_t> violated = violatedElements(pb, s);
  if (violated.empty()) return {};
  const std::vector<double> start = s.t;  // after the sampling: the values outside the patches
  const auto triangleCount = static_cast<std::uint32_t>(pb.triangles.size());
  std::vector<std::uint32_t> stamp(pb.triangles.size() + pb.checks.size(), 0);
  std::uint32_t round = 0;
  std::vector<int> ring(pb.vertexCount);
  std::vector<std::uint32_t> frontier, next, changed;
  for (;;) {
    // Terrain first: road landmarks join the core only for an element none of whose terrain
    // landmarks can still move back (the roads are fixed in step two, Sec. 5.2).
    for (const std::uint32_t e : violated) {
      const std::array<std::uint32_t, 3> verts = elementVertices(pb, e);
      bool terrainCanMove = false;
      for (const std::uint32_t v : verts) terrainCanMove = terrainCanMove || (!pb.isRoad[v] && s.t[v] != 0);
      for (const std::uint32_t v : verts) {
        if (s.t[v] != 0 && (!pb.isRoad[v] || !terrainCanMove)) core[v] = 1;
      }
    }
    // Breadth-first rings from the core, rings + 1 meaning "outside".
    std::fill(ring.begin(), ring.end(), rings + 1);
    frontier.clear();
    for (std::uint32_t v = 0; v < pb.vertexCount; ++v) {
      if (core[v]) {
        ring[v] = 0;
        frontier.push_back(v);
      }
    }
    for (int k = 1; k <= rings && !frontier.empty(); ++k) {
      next.clear();
      for (const std::uint32_t v : frontier) {
        for (const std::uint32_t j : pb.neighbours.row(v)) {
          if (ring[j] > k) {
            ring[j] = k;
            next.push_back(j);
          }
        }
      }
      frontier.swap(next);
    }
    // Only elements touching a vertex whose t changed can be violated now: the others were valid
    // (the vertices of every violated element joined the core, and their t changed).
    ++round;
    violated.clear();
    auto recheck = [&](std::uint32_t e) {
      if (stamp[e] == round) return;
      stamp[e] = round;
      if (!elementValid(pb, s, e)) violated.push_back(e);
    };
    changed.clear();
    for (std::uint32_t v = 0; v < pb.vertexCount; ++v) {
      const bool faded = ring[v] <= rings && (core[v] || !pb.isRoad[v]);  // roads: core or untouched
      const double tv = faded ? start[v] * ring[v] / (rings + 1) : start[v];
      if (tv != s.t[v]) {
        setT(pb, s, v, tv);
        changed.push_back(v);
      }
    }
    for (const std::uint32_t v : changed) {
      for (const std::uint32_t k : pb.incidentTriangles.row(v)) recheck(k);
      for (const std::uint32_t c : pb.checksOfVertex.row(v)) recheck(triangleCount + c);
      for (const std::uint32_t c : pb.checksOfEndpoint.row(v)) recheck(triangleCount + c);
    }
    if (violated.empty()) break;
  }
  std::vector<std::uint32_t> patch;
  for (std::uint32_t v = 0; v < pb.vertexCount; ++v) {
    if (pb.movable[v] && ring[v] <= rings && (core[v] || !pb.isRoad[v])) patch.push_back(v);
  }
  return patch;
}

/// The last resort behind the verification: reset to t = 0 every vertex in a remaining violation
/// until none is left (ends for the same reason as pullBack). Marks the vertices reset.
void fallBackUntilValid(const Problem& pb, State& s, std::vector<std::uint8_t>& fellBack) {
  auto reset = [&](std::uint32_t v) {
    if (s.t[v] == 0) return;
    setT(pb, s, v, 0);
    fellBack[v] = 1;
  };
  for (;;) {
    bool found = false;
    for (std::size_t k = 0; k < pb.triangles.size(); ++k) {
      const auto& tri = pb.triangles[k];
      if (orient(s.r[tri[0]], s.r[tri[1]], s.r[tri[2]]) == pb.triangleSign[k]) continue;
      found = true;
      for (const std::uint32_t v : tri) reset(v);
    }
    for (std::uint32_t c = 0; c < pb.checks.size(); ++c) {
      const std::uint32_t i = pb.checks[c].landmark;
      if (sideHolds(pb, s, c, landmarkR(pb, s, i))) continue;
      found = true;
      const RoadEdge& e = pb.roadEdges[pb.checks[c].roadEdge];
      reset(pb.vertexOf[i]);
      reset(pb.vertexOf[e[0]]);
      reset(pb.vertexOf[e[1]]);
    }
    if (!found) return;
  }
}

ErrorList validate(std::span<const ArrangeLandmark> landmarks, std::span<const RoadEdge> roadEdges,
                   const ArrangeOptions& o) {
  ErrorList errors;
  constexpr std::size_t kMaxReported = 20;
  auto add = [&](std::string message) {
    if (errors.errors.size() < kMaxReported) errors.addError(std::move(message));
  };
  auto finiteXY = [](ScreenXY v) { return std::isfinite(v.x) && std::isfinite(v.y); };
  if (landmarks.size() >= UINT32_MAX) add("arrange: too many landmarks");
  for (std::size_t i = 0; i < landmarks.size(); ++i) {
    if (!finiteXY(landmarks[i].p) || !finiteXY(landmarks[i].q)) {
      add("arrange: landmark " + std::to_string(i) + " has a non-finite p or q");
    }
  }
  for (std::size_t k = 0; k < roadEdges.size(); ++k) {
    for (const std::uint32_t end : roadEdges[k]) {
      if (end >= landmarks.size()) {
        add("arrange: road edge " + std::to_string(k) + " names landmark " + std::to_string(end) + " of " +
            std::to_string(landmarks.size()));
      } else if (landmarks[end].kind != LandmarkKind::Road) {
        add("arrange: road edge " + std::to_string(k) + " names terrain landmark " + std::to_string(end));
      }
    }
  }
  auto nonNegative = [](double x) { return std::isfinite(x) && x >= 0; };
  if (!nonNegative(o.ka) || !nonNegative(o.kb) || !nonNegative(o.kc)) add("arrange: ka, kb, kc must be >= 0");
  if (!nonNegative(o.delta)) add("arrange: delta must be >= 0");
  if (!nonNegative(o.tolerancePx) || !nonNegative(o.degenerateDistancePx)) {
    add("arrange: tolerancePx and degenerateDistancePx must be >= 0");
  }
  if (!(o.stepScale > 0 && o.stepScale < 2)) add("arrange: stepScale must be in (0, 2)");
  if (o.maxRoadIterations < 0 || o.maxTerrainIterations < 0 || o.maxPolishIterations < 0 || o.maxBacktracks < 0) {
    add("arrange: iteration and backtrack counts must be >= 0");
  }
  if (o.sideSamples < 2) add("arrange: sideSamples must be >= 2");
  if (o.fallbackRings < 0 || o.maxApproachSweeps < 0) add("arrange: fallbackRings and maxApproachSweeps must be >= 0");
  return errors;
}

/// Steps 1 and 2 of the outline: the CDT and the flat lists.
Result<Problem> buildProblem(std::span<const ArrangeLandmark> landmarks, std::span<const RoadEdge> roadEdges,
                             const ArrangeOptions& o, ArrangeResult& out, ErrorList& warnings) {
  const auto n = static_cast<std::uint32_t>(landmarks.size());
  const std::vector<CdtPoint> points = detail::arrangementCdtPoints(landmarks);
  Result<detail::CdtMesh> built = detail::buildConstrainedDelaunay(points, roadEdges);
  if (!built.ok()) {
    Result<Problem> failed;
    failed.errors = built.errors;
    return failed;
  }
  const detail::CdtMesh& mesh = *built.value;

  Problem pb;
  pb.roadEdges.assign(roadEdges.begin(), roadEdges.end());
  pb.vertexOf = mesh.pointVertex;
  pb.vertexCount = mesh.pointVertexCount;
  const std::uint32_t nv = pb.vertexCount;
  out.steinerVertices = mesh.vertexCount() - nv;
  out.mergedDuplicates = n - nv;
  if (out.mergedDuplicates > 0) {
    warnings.addWarning("arrange: " + std::to_string(out.mergedDuplicates) +
                        " landmarks share another landmark's q and move with it");
  }

  pb.lq.resize(n);
  pb.ld.resize(n);
  std::vector<std::pair<std::uint32_t, std::uint32_t>> entries;
  entries.reserve(n);
  for (std::uint32_t i = 0; i < n; ++i) {
    pb.lq[i] = landmarks[i].q;
    pb.ld[i] = {landmarks[i].p.x - landmarks[i].q.x, landmarks[i].p.y - landmarks[i].q.y};
    entries.emplace_back(pb.vertexOf[i], i);
  }
  pb.members = buildLists(nv, entries);

  pb.rep.resize(nv);
  pb.q.resize(nv);
  pb.d.resize(nv);
  pb.p.resize(nv);
  pb.dd.resize(nv);
  pb.isRoad.assign(nv, 0);
  pb.movable.assign(nv, 0);
  for (std::uint32_t v = 0; v < nv; ++v) {
    const auto members = pb.members.row(v);
    std::uint32_t rep = members.front();
    for (const std::uint32_t i : members) {
      if (landmarks[i].kind == LandmarkKind::Road) {
        pb.isRoad[v] = 1;
        rep = i;
        break;
      }
    }
    pb.rep[v] = rep;
    pb.q[v] = landmarks[rep].q;
    pb.p[v] = landmarks[rep].p;
    pb.d[v] = pb.ld[rep];
    pb.dd[v] = pb.d[v].x * pb.d[v].x + pb.d[v].y * pb.d[v].y;
    pb.movable[v] = std::sqrt(pb.dd[v]) > o.degenerateDistancePx ? 1 : 0;
  }

  // Neighbours: CDT edges between landmark vertices, plus every road edge (see file comment).
  std::vector<std::pair<std::uint32_t, std::uint32_t>> pairs;
  pairs.reserve(mesh.edges.size() + roadEdges.size());
  for (const auto& e : mesh.edges) {
    if (e[0] < nv && e[1] < nv) pairs.emplace_back(std::min(e[0], e[1]), std::max(e[0], e[1]));
  }
  std::size_t zeroLength = 0;
  for (const RoadEdge& e : roadEdges) {
    const std::uint32_t a = pb.vertexOf[e[0]], b = pb.vertexOf[e[1]];
    if (a == b) {
      ++zeroLength;
      continue;
    }
    pairs.emplace_back(std::min(a, b), std::max(a, b));
  }
  if (zeroLength > 0) {
    warnings.addWarning("arrange: " + std::to_string(zeroLength) + " road edges have zero length in q (skipped)");
  }
  std::sort(pairs.begin(), pairs.end());
  pairs.erase(std::unique(pairs.begin(), pairs.end()), pairs.end());
  out.neighbourPairs = pairs.size();
  entries.clear();
  for (const auto& [a, b] : pairs) {
    entries.emplace_back(a, b);
    entries.emplace_back(b, a);
  }
  pb.neighbours = buildLists(nv, entries);
  pb.restLength.resize(pb.neighbours.items.size());
  for (std::uint32_t v = 0; v < nv; ++v) {
    for (std::uint32_t k = pb.neighbours.start[v]; k < pb.neighbours.start[v + 1]; ++k) {
      const ScreenXY qj = pb.q[pb.neighbours.items[k]];
      pb.restLength[k] = std::sqrt((qj.x - pb.q[v].x) * (qj.x - pb.q[v].x) + (qj.y - pb.q[v].y) * (qj.y - pb.q[v].y));
    }
  }

  // Triangles among landmark vertices; a face degenerate in q (the exact CDT makes none) is dropped
  // because no r could ever match its orientation.
  entries.clear();
  for (const auto& f : mesh.faces) {
    if (f[0] >= nv || f[1] >= nv || f[2] >= nv) continue;
    const int sign = orient(pb.q[f[0]], pb.q[f[1]], pb.q[f[2]]);
    if (sign == 0) continue;
    const auto k = static_cast<std::uint32_t>(pb.triangles.size());
    pb.triangles.push_back(f);
    pb.triangleSign.push_back(sign);
    pb.triangleRoadOnly.push_back(pb.isRoad[f[0]] && pb.isRoad[f[1]] && pb.isRoad[f[2]] ? 1 : 0);
    for (const std::uint32_t v : f) entries.emplace_back(v, k);
  }
  pb.incidentTriangles = buildLists(nv, entries);

  // Side checks: terrain landmarks in the 1-ring of each road edge's chain (arrange_landmarks.h, SideCheck).
  entries.clear();
  for (const auto& e : mesh.edges) {
    entries.emplace_back(e[0], e[1]);
    entries.emplace_back(e[1], e[0]);
  }
  const FlatLists cdtAdjacency = buildLists(mesh.vertexCount(), entries);
  std::vector<std::pair<std::uint32_t, std::uint32_t>> found;  // (landmark, road edge)
  for (std::uint32_t k = 0; k < roadEdges.size(); ++k) {
    const ScreenXY qa = pb.lq[roadEdges[k][0]], qb = pb.lq[roadEdges[k][1]];
    for (const std::uint32_t c : mesh.constraintChains[k]) {
      for (const std::uint32_t w : cdtAdjacency.row(c)) {
        if (w >= nv) continue;
        for (const std::uint32_t i : pb.members.row(w)) {
          if (landmarks[i].kind == LandmarkKind::Terrain && orient(qa, qb, pb.lq[i]) != 0) found.emplace_back(i, k);
        }
      }
    }
  }
  std::sort(found.begin(), found.end());
  found.erase(std::unique(found.begin(), found.end()), found.end());
  entries.clear();
  for (const auto& [i, k] : found) {
    const auto c = static_cast<std::uint32_t>(pb.checks.size());
    pb.checks.push_back({i, k});
    pb.checkSign.push_back(orient(pb.lq[roadEdges[k][0]], pb.lq[roadEdges[k][1]], pb.lq[i]));
    entries.emplace_back(pb.vertexOf[i], c);
  }
  pb.checksOfVertex = buildLists(nv, entries);
  entries.clear();
  for (std::uint32_t c = 0; c < pb.checks.size(); ++c) {
    const RoadEdge& e = roadEdges[pb.checks[c].roadEdge];
    entries.emplace_back(pb.vertexOf[e[0]], c);
    if (pb.vertexOf[e[1]] != pb.vertexOf[e[0]]) entries.emplace_back(pb.vertexOf[e[1]], c);
  }
  pb.checksOfEndpoint = buildLists(nv, entries);

  Result<Problem> result;
  result.value = std::move(pb);
  return result;
}

}  // namespace

std::size_t countFoldOvers(std::span<const ScreenXY> q, std::span<const ScreenXY> r,
                           std::span<const ArrangeTriangle> triangles) {
  std::size_t count = 0;
  const std::size_t n = std::min(q.size(), r.size());
  for (const ArrangeTriangle& tri : triangles) {
    if (tri[0] >= n || tri[1] >= n || tri[2] >= n) continue;
    const int inR = orient(r[tri[0]], r[tri[1]], r[tri[2]]);
    if (inR == 0 || inR != orient(q[tri[0]], q[tri[1]], q[tri[2]])) ++count;
  }
  return count;
}

std::size_t countSideViolations(std::span<const ScreenXY> q, std::span<const ScreenXY> r,
                                std::span<const RoadEdge> roadEdges, std::span<const SideCheck> checks) {
  std::size_t count = 0;
  const std::size_t n = std::min(q.size(), r.size());
  for (const SideCheck& c : checks) {
    if (c.landmark >= n || c.roadEdge >= roadEdges.size()) continue;
    const RoadEdge& e = roadEdges[c.roadEdge];
    if (e[0] >= n || e[1] >= n) continue;
    const int inQ = orient(q[e[0]], q[e[1]], q[c.landmark]);
    if (inQ == 0) continue;
    if (orient(r[e[0]], r[e[1]], r[c.landmark]) != inQ) ++count;
  }
  return count;
}

Result<ArrangeResult> arrangeLandmarks(std::span<const ArrangeLandmark> landmarks, std::span<const RoadEdge> roadEdges,
                                       const ArrangeOptions& options, std::span<const double> initialT) {
  Result<ArrangeResult> result;
  result.errors = validate(landmarks, roadEdges, options);
  if (!initialT.empty() && initialT.size() != landmarks.size()) {
    result.errors.addError("arrange: initialT has " + std::to_string(initialT.size()) + " values for " +
                           std::to_string(landmarks.size()) + " landmarks");
  }
  for (std::size_t i = 0; i < initialT.size() && !result.errors.hasErrors(); ++i) {
    if (!std::isfinite(initialT[i])) result.errors.addError("arrange: initialT[" + std::to_string(i) + "] is not finite");
  }
  if (result.errors.hasErrors()) return result;

  ArrangeResult out;
  const auto cdtStart = std::chrono::steady_clock::now();
  Result<Problem> built = buildProblem(landmarks, roadEdges, options, out, result.errors);
  if (!built.ok()) {
    result.errors.merge(built.errors);
    return result;
  }
  const Problem& pb = *built.value;
  out.cdtMs = msSince(cdtStart);

  const auto springsStart = std::chrono::steady_clock::now();
  // Initial t: 0 (the paper's start, the CDT of q) or the caller's warm start, clamped.
  State s;
  s.t.assign(pb.vertexCount, 0);
  s.r = pb.q;
  for (std::uint32_t v = 0; v < pb.vertexCount && !initialT.empty(); ++v) {
    if (pb.movable[v]) setT(pb, s, v, std::clamp(initialT[pb.rep[v]], -options.delta, 1 + options.delta));
  }
  std::vector<std::uint32_t> roads, terrain;
  for (std::uint32_t v = 0; v < pb.vertexCount; ++v) {
    if (!pb.movable[v]) continue;
    (pb.isRoad[v] ? roads : terrain).push_back(v);
  }

  // Step one: the road landmarks, terrain fixed at its initial t.
  out.roadIterations = relax(pb, s, roads, 1, false, options.maxRoadIterations, options);
  // Step two: the terrain with the roads fixed (file comment, a).
  out.terrainIterations = relax(pb, s, terrain, 0, false, options.maxTerrainIterations, options);
  const std::vector<double> relaxed = s.t;
  // Validity (file comment, b to e): the paper's sampling, the pull-back of what is left, the
  // checked approach of the pulled-back patches, the checked relaxation of the terrain held back
  // and its neighbours.
  std::vector<std::uint8_t> sampled(pb.vertexCount, 0), heldBack(pb.vertexCount, 0);
  restoreBySampling(pb, s, options, sampled);
  const std::vector<double> target = s.t;
  std::vector<std::uint8_t> core(pb.vertexCount, 0);
  const std::vector<std::uint32_t> patch = pullBack(pb, s, options.fallbackRings, core);
  out.approachSweeps = approach(pb, s, target, patch, options);
  for (std::uint32_t v = 0; v < pb.vertexCount; ++v) {
    heldBack[v] = std::fabs(relaxed[v] - s.t[v]) * std::sqrt(pb.dd[v]) > options.tolerancePx ? 1 : 0;
  }
  std::vector<std::uint32_t> touched;
  for (const std::uint32_t v : terrain) {
    bool near = heldBack[v];
    for (const std::uint32_t j : pb.neighbours.row(v)) near = near || heldBack[j];
    if (near) touched.push_back(v);
  }
  out.polishIterations = relax(pb, s, touched, 0, true, options.maxPolishIterations, options);
  std::vector<std::uint8_t> fellBack(pb.vertexCount, 0);

  const std::size_t n = landmarks.size();
  std::vector<ScreenXY> q(n);
  for (std::uint32_t i = 0; i < n; ++i) q[i] = landmarks[i].q;
  out.triangles.reserve(pb.triangles.size());
  for (const auto& tri : pb.triangles) out.triangles.push_back({pb.rep[tri[0]], pb.rep[tri[1]], pb.rep[tri[2]]});
  out.sideChecks = pb.checks;
  auto publish = [&] {
    out.r.resize(n);
    out.t.resize(n);
    for (std::uint32_t i = 0; i < n; ++i) {
      out.t[i] = s.t[pb.vertexOf[i]];
      out.r[i] = landmarkR(pb, s, i);
    }
    out.foldOvers = countFoldOvers(q, out.r, out.triangles);
    out.sideViolations = countSideViolations(q, out.r, roadEdges, out.sideChecks);
  };
  // Verification with the public definitions; by construction both counts are 0. Should they not
  // be, the last resort resets the landmarks involved to t = 0 until they are.
  publish();
  if (out.foldOvers > 0 || out.sideViolations > 0) {
    result.errors.addWarning("arrange: verification found " + std::to_string(out.foldOvers) + " fold-overs and " +
                             std::to_string(out.sideViolations) + " side violations; resetting them to t = 0");
    fallBackUntilValid(pb, s, fellBack);
    publish();
  }
  for (std::uint32_t v = 0; v < pb.vertexCount; ++v) {
    const std::size_t members = pb.members.row(v).size();
    if (fellBack[v] || (core[v] && s.t[v] == 0 && relaxed[v] != 0)) out.fallbacks += members;
    if (heldBack[v]) out.heldBack += members;
    if (sampled[v]) out.restoredBySampling += members;
  }
  if (out.fallbacks > 0) {
    result.errors.addWarning("arrange: " + std::to_string(out.fallbacks) + " landmarks fell back to t = 0");
  }
  out.springsMs = msSince(springsStart);
  result.value = std::move(out);
  return result;
}

}  // namespace clearroute::detail
