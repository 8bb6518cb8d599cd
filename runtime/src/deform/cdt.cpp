// clearroute deform: the constrained Delaunay triangulation of the landmarks' horizontal-plane
// positions q_i with the road edges as constraints (Takahashi et al. 2006, Sec. 5.2, Fig. 6(d)).
// Contract in cdt.h; rationale and measurements in docs/design/cdt.md.
//
// Outline (top to bottom in buildConstrainedDelaunay):
//   1. validate; order the points along a Hilbert curve (each insertion's walk then starts next
//      to the point);
//   2. all points collinear (or fewer than three distinct): the 1D answer, edges in line order;
//   3. otherwise start from the first non-degenerate triangle and insert every point: locate it by
//      a visibility walk from the previous point's triangle, split the triangle (or the edge it
//      lies on) and restore the Delaunay property by Lawson flips (Lawson 1977; iterative, a stack
//      of triangles around the new vertex). A point equal to a vertex joins that vertex;
//   4. insert the constraints one by one as a work list of pieces (u, w): walk from u towards w
//      through the triangles the segment crosses; a vertex exactly on the segment ends the piece
//      there (the rest is a new piece); a constrained edge crossed gets a Steiner vertex at the
//      crossing (below) and the piece is split there; otherwise the crossed triangles are removed
//      and the two pseudo-polygons either side of the new edge re-triangulated, each by Anglada's
//      choice of the vertex whose circle through the edge is empty (Anglada 1997, "An improved
//      incremental algorithm for constructing restricted Delaunay triangulations"; an explicit
//      task stack instead of recursion), which is the constrained Delaunay triangulation of the
//      pseudo-polygon, so no flips follow;
//   5. the mesh: vertices in creation order, finite faces, each finite edge once, the chains.
//
// The triangles: counterclockwise (orient2d > 0) vertex triples with, per edge, the neighbour
// across it and a constrained flag. The convex hull is closed by "ghost" triangles that join each
// hull edge to a vertex at infinity, so every triangle has three neighbours and points outside the
// hull are inserted like any other: a ghost's circumcircle is the open half-plane beyond its hull
// edge, and the Lawson flips of ghosts walk the hull into convex shape.
//
// Steiner vertices (crossing constraints, as CGAL's Constrained_triangulation_plus_2 does): the
// crossing of the piece (u, w) with the constrained edge (c, d) is computed in doubles, and again
// from the exact orientations if the first point is not strictly inside the two triangles beside
// (c, d). If neither is, or the point is within 4 units in the last place of c or d, the piece
// goes through the nearer of c and d instead (the only rounded decisions; the result is still a
// valid CDT of the vertices and constrained edges it reports). Every constraint's chain is kept up to date as its edges
// are split, through a map from constrained edge to the input constraints that own it (overlapping constraints share
// edges).
//
// Robustness: every decision is an exact predicate (predicates.h), so walks end (a visibility walk
// ends in a Delaunay triangulation; a step cap falls back to a scan all the same), and any
// inconsistency is reported as an error, never thrown. Allocation failure is caught at the top.
#include "deform/cdt.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <exception>
#include <limits>
#include <new>
#include <string>
#include <unordered_map>
#include <utility>

namespace clearroute::detail {
namespace {

constexpr std::uint32_t kNone = 0xFFFFFFFFu;
constexpr std::uint32_t kInfinite = 0xFFFFFFFEu;  // the vertex at infinity of ghost triangles
constexpr double kMaxCoordinate = 0x1p200;        // predicates.h's exact range

int next3(int i) {
  return i == 2 ? 0 : i + 1;
}
int prev3(int i) {
  return i == 0 ? 2 : i - 1;
}

std::uint64_t edgeKey(std::uint32_t a, std::uint32_t b) {
  const std::uint32_t lo = std::min(a, b), hi = std::max(a, b);
  return (static_cast<std::uint64_t>(lo) << 32) | hi;
}

std::uint64_t halfEdgeKey(std::uint32_t from, std::uint32_t to) {
  return (static_cast<std::uint64_t>(from) << 32) | to;
}

struct Triangle {
  std::array<std::uint32_t, 3> v{};   ///< counterclockwise; kInfinite in one slot for a ghost
  std::array<std::uint32_t, 3> n{};   ///< n[i]: the neighbour across the edge opposite v[i]
  std::array<bool, 3> constrained{};  ///< the edge opposite v[i] is part of a constraint
};

bool isGhost(const Triangle& t) {
  return t.v[0] == kInfinite || t.v[1] == kInfinite || t.v[2] == kInfinite;
}

int indexOf(const Triangle& t, std::uint32_t vertex) {
  for (int k = 0; k < 3; ++k)
    if (t.v[k] == vertex) return k;
  return -1;
}

/// Point order along a Hilbert curve over the points' bounding box (65,536 cells a side), ties by
/// input index.
std::vector<std::uint32_t> hilbertOrder(std::span<const CdtPoint> points) {
  double x0 = std::numeric_limits<double>::infinity(), y0 = x0, x1 = -x0, y1 = -x0;
  for (const CdtPoint& p : points) {
    x0 = std::min(x0, p.x), x1 = std::max(x1, p.x);
    y0 = std::min(y0, p.y), y1 = std::max(y1, p.y);
  }
  constexpr std::uint32_t kSide = 1u << 16;
  const double extent = std::max(x1 - x0, y1 - y0);
  const double scale = extent > 0 && std::isfinite(extent) ? (kSide - 1) / extent : 0.0;
  auto cell = [&](double v, double origin) {
    return static_cast<std::uint32_t>(std::clamp((v - origin) * scale, 0.0, static_cast<double>(kSide - 1)));
  };
  std::vector<std::uint64_t> keys(points.size());
  for (std::size_t i = 0; i < points.size(); ++i) {
    std::uint32_t x = cell(points[i].x, x0), y = cell(points[i].y, y0);
    std::uint64_t d = 0;
    for (std::uint32_t s = kSide / 2; s > 0; s /= 2) {
      const std::uint32_t rx = (x & s) != 0 ? 1 : 0, ry = (y & s) != 0 ? 1 : 0;
      d += static_cast<std::uint64_t>(s) * s * ((3 * rx) ^ ry);
      if (ry == 0) {  // rotate the quadrant so the curve stays continuous
        if (rx == 1) {
          x = kSide - 1 - x;
          y = kSide - 1 - y;
        }
        std::swap(x, y);
      }
    }
    keys[i] = (d << 32) | i;
  }
  std::sort(keys.begin(), keys.end());
  std::vector<std::uint32_t> order(points.size());
  for (std::size_t i = 0; i < keys.size(); ++i) order[i] = static_cast<std::uint32_t>(keys[i] & 0xFFFFFFFFu);
  return order;
}

bool samePoint(CdtPoint a, CdtPoint b) {
  return a.x == b.x && a.y == b.y;
}

/// Step 2: every point on one line (or all on one spot). Vertices in line order (lexicographic
/// order is line order for collinear points), an edge between each consecutive pair, each chain
/// the vertices between its ends.
CdtMesh collinearMesh(std::span<const CdtPoint> points, std::span<const std::array<std::uint32_t, 2>> constraints) {
  CdtMesh mesh;
  std::vector<std::uint32_t> byPosition(points.size());
  for (std::uint32_t i = 0; i < byPosition.size(); ++i) byPosition[i] = i;
  std::sort(byPosition.begin(), byPosition.end(), [&](std::uint32_t a, std::uint32_t b) {
    if (points[a].x != points[b].x) return points[a].x < points[b].x;
    if (points[a].y != points[b].y) return points[a].y < points[b].y;
    return a < b;
  });
  mesh.pointVertex.assign(points.size(), 0);
  for (const std::uint32_t i : byPosition) {
    if (mesh.vertices.empty() || !samePoint(mesh.vertices.back(), points[i])) {
      if (!mesh.vertices.empty()) mesh.edges.push_back({mesh.vertexCount() - 1, mesh.vertexCount()});
      mesh.vertices.push_back(points[i]);
    }
    mesh.pointVertex[i] = mesh.vertexCount() - 1;
  }
  mesh.pointVertexCount = mesh.vertexCount();
  mesh.constraintChains.resize(constraints.size());
  for (std::size_t k = 0; k < constraints.size(); ++k) {
    const std::uint32_t a = mesh.pointVertex[constraints[k][0]], b = mesh.pointVertex[constraints[k][1]];
    auto& chain = mesh.constraintChains[k];
    if (a < b)
      for (std::uint32_t v = a; v <= b; ++v) chain.push_back(v);
    else if (a > b)
      for (std::uint32_t v = a + 1; v-- > b;) chain.push_back(v);
  }
  return mesh;
}

/// The incremental triangulator (steps 3 to 5). Failure is a message, never an exception.
class Triangulator {
 public:
  Triangulator(std::span<const CdtPoint> points, std::span<const std::array<std::uint32_t, 2>> constraints)
      : points_(points), constraints_(constraints) {}

  /// Steps 3 and 4. `order`: the insertion order; `first`: indices into `order` of the three
  /// points of a counterclockwise starting triangle.
  void run(const std::vector<std::uint32_t>& order, std::array<std::size_t, 3> first) {
    pointVertex_.assign(points_.size(), kNone);
    const std::size_t n = points_.size();
    tris_.reserve(2 * n + 8);
    pos_.reserve(n + 16);
    vertexTriangle_.reserve(n + 16);
    std::array<std::uint32_t, 3> v{};
    for (int k = 0; k < 3; ++k) {
      v[k] = addVertex(points_[order[first[k]]]);
      pointVertex_[order[first[k]]] = v[k];
    }
    start(v[0], v[1], v[2]);
    std::uint32_t hint = 0;
    for (std::size_t k = 0; k < order.size() && ok(); ++k) {
      const std::uint32_t i = order[k];
      if (pointVertex_[i] != kNone) continue;
      const Location at = locate(points_[i], hint);
      if (!ok()) return;
      if (at.where == Where::OnVertex) {
        pointVertex_[i] = tris_[at.triangle].v[at.index];
      } else {
        const std::uint32_t p = addVertex(points_[i]);
        pointVertex_[i] = p;
        if (at.where == Where::OnEdge)
          splitEdge(at.triangle, at.index, p);
        else
          splitTriangle(at.triangle, p);
        legalize(p);
      }
      hint = vertexTriangle_[pointVertex_[i]];
    }
    pointVertexCount_ = static_cast<std::uint32_t>(pos_.size());

    // A constraint with the same two end vertices as an earlier one is not inserted again (its
    // chain is the earlier one's, copied once every split is done).
    chains_.resize(constraints_.size());
    const std::size_t m = constraints_.size();
    // Pieces: one per constraint, two more per vertex found on it and per crossing (at most m^2).
    workLeft_ = 1024 + 8 * (n + m) * (m + 1);
    std::unordered_map<std::uint64_t, std::uint32_t> firstWithEnds;
    std::vector<std::pair<std::uint32_t, std::uint32_t>> repeats;  // (constraint, earlier constraint)
    for (std::uint32_t k = 0; k < m && ok(); ++k) {
      const std::uint32_t a = pointVertex_[constraints_[k][0]], b = pointVertex_[constraints_[k][1]];
      const auto [it, fresh] = firstWithEnds.try_emplace(edgeKey(a, b), k);
      if (fresh)
        insertConstraint(k, a, b);
      else
        repeats.emplace_back(k, it->second);
    }
    for (const auto& [k, earlier] : repeats) {
      chains_[k] = chains_[earlier];
      if (!chains_[k].empty() && chains_[k].front() != pointVertex_[constraints_[k][0]])
        std::reverse(chains_[k].begin(), chains_[k].end());
    }
  }

  [[nodiscard]] bool ok() const { return error_.empty(); }
  [[nodiscard]] const std::string& error() const { return error_; }

  /// Step 5.
  CdtMesh mesh() {
    CdtMesh mesh;
    mesh.vertices = std::move(pos_);
    mesh.pointVertexCount = pointVertexCount_;
    mesh.pointVertex = std::move(pointVertex_);
    mesh.constraintChains = std::move(chains_);
    mesh.faces.reserve(tris_.size());
    for (std::uint32_t t = 0; t < tris_.size(); ++t) {
      const Triangle& tri = tris_[t];
      if (isGhost(tri)) continue;
      mesh.faces.push_back(tri.v);
      for (int k = 0; k < 3; ++k) {
        if (isGhost(tris_[tri.n[k]]) || tri.n[k] > t) mesh.edges.push_back({tri.v[next3(k)], tri.v[prev3(k)]});
      }
    }
    return mesh;
  }

 private:
  enum class Where { Inside, OnEdge, OnVertex, Outside };
  struct Location {
    Where where = Where::Inside;
    std::uint32_t triangle = kNone;
    int index = 0;  ///< OnEdge: the edge opposite v[index]; OnVertex: v[index]
  };

  void fail(std::string message) {
    if (error_.empty()) error_ = "cdt: internal inconsistency: " + std::move(message);
  }

  CdtPoint at(std::uint32_t v) const { return pos_[v]; }

  std::uint32_t addVertex(CdtPoint p) {
    pos_.push_back(p);
    vertexTriangle_.push_back(kNone);
    return static_cast<std::uint32_t>(pos_.size() - 1);
  }

  std::uint32_t newTriangle() {
    tris_.emplace_back();
    return static_cast<std::uint32_t>(tris_.size() - 1);
  }

  void set(std::uint32_t t, std::array<std::uint32_t, 3> v, std::array<std::uint32_t, 3> n,
           std::array<bool, 3> constrained) {
    tris_[t] = {v, n, constrained};
    for (const std::uint32_t x : v)
      if (x != kInfinite) vertexTriangle_[x] = t;
  }

  /// In triangle t, the neighbour pointer to `from` now points to `to`.
  void replaceNeighbour(std::uint32_t t, std::uint32_t from, std::uint32_t to) {
    for (std::uint32_t& nb : tris_[t].n)
      if (nb == from) {
        nb = to;
        return;
      }
    fail("triangle " + std::to_string(t) + " is not a neighbour of " + std::to_string(from));
  }

  int edgeIndexTo(std::uint32_t t, std::uint32_t neighbour) const {
    for (int k = 0; k < 3; ++k)
      if (tris_[t].n[k] == neighbour) return k;
    return -1;
  }

  /// The first triangle and its three ghosts (step 3).
  void start(std::uint32_t a, std::uint32_t b, std::uint32_t c) {
    const std::uint32_t t = newTriangle(), ga = newTriangle(), gb = newTriangle(), gc = newTriangle();
    // ga, gb, gc: the ghosts beyond the edges opposite a, b and c.
    set(t, {a, b, c}, {ga, gb, gc}, {});
    set(gc, {b, a, kInfinite}, {gb, ga, t}, {});
    set(ga, {c, b, kInfinite}, {gc, gb, t}, {});
    set(gb, {a, c, kInfinite}, {ga, gc, t}, {});
  }

  /// Whether p lies strictly inside the circumcircle of triangle t (for a ghost: strictly beyond
  /// its hull edge).
  bool encroaches(std::uint32_t t, CdtPoint p) const {
    const Triangle& tri = tris_[t];
    for (int k = 0; k < 3; ++k)
      if (tri.v[k] == kInfinite) return orient2d(at(tri.v[next3(k)]), at(tri.v[prev3(k)]), p) > 0;
    return incircle(at(tri.v[0]), at(tri.v[1]), at(tri.v[2]), p) > 0;
  }

  /// Where p is, by a visibility walk from triangle `from` (step 3). The walk ends in a Delaunay
  /// triangulation; should it not, a scan of every triangle answers instead.
  Location locate(CdtPoint p, std::uint32_t from) {
    std::uint32_t t = from < tris_.size() ? from : 0;
    if (isGhost(tris_[t])) t = tris_[t].n[indexOf(tris_[t], kInfinite)];
    std::uint32_t came = kNone;
    for (std::size_t steps = 0; steps <= tris_.size(); ++steps) {
      const Triangle& tri = tris_[t];
      if (isGhost(tri)) return {Where::Outside, t, 0};
      bool moved = false;
      int zeros = 0, zeroEdge[2] = {0, 0};
      for (int k = 0; k < 3 && !moved; ++k) {
        if (tri.n[k] == came) continue;  // p is strictly on this side of the edge we came through
        const int o = orient2d(at(tri.v[next3(k)]), at(tri.v[prev3(k)]), p);
        if (o < 0) {
          came = t;
          t = tri.n[k];
          moved = true;
        } else if (o == 0) {
          zeroEdge[std::min(zeros, 1)] = k;
          ++zeros;
        }
      }
      if (moved) continue;
      return classify(t, zeros, zeroEdge[0], zeroEdge[1]);
    }
    return scan(p);
  }

  Location classify(std::uint32_t t, int zeros, int e0, int e1) const {
    if (zeros == 0) return {Where::Inside, t, 0};
    if (zeros == 1) return {Where::OnEdge, t, e0};
    return {Where::OnVertex, t, 3 - e0 - e1};  // the vertex both zero edges share
  }

  Location scan(CdtPoint p) {
    for (std::uint32_t t = 0; t < tris_.size(); ++t) {
      const Triangle& tri = tris_[t];
      if (isGhost(tri)) continue;
      int zeros = 0, zeroEdge[2] = {0, 0};
      bool inside = true;
      for (int k = 0; k < 3 && inside; ++k) {
        const int o = orient2d(at(tri.v[next3(k)]), at(tri.v[prev3(k)]), p);
        if (o < 0) inside = false;
        if (o == 0) zeroEdge[std::min(zeros++, 1)] = k;
      }
      if (inside) return classify(t, zeros, zeroEdge[0], zeroEdge[1]);
    }
    for (std::uint32_t t = 0; t < tris_.size(); ++t)
      if (isGhost(tris_[t]) && encroaches(t, p)) return {Where::Outside, t, 0};
    fail("no triangle holds a point");
    return {};
  }

  /// Splits triangle t (possibly a ghost) at the new vertex p into three.
  void splitTriangle(std::uint32_t t, std::uint32_t p) {
    const Triangle old = tris_[t];
    const auto [a, b, c] = old.v;
    const std::uint32_t t1 = newTriangle(), t2 = newTriangle();
    set(t, {a, b, p}, {t1, t2, old.n[2]}, {false, false, old.constrained[2]});
    set(t1, {b, c, p}, {t2, t, old.n[0]}, {false, false, old.constrained[0]});
    set(t2, {c, a, p}, {t, t1, old.n[1]}, {false, false, old.constrained[1]});
    replaceNeighbour(old.n[0], t, t1);
    replaceNeighbour(old.n[1], t, t2);
    flipStack_.push_back(t);
    flipStack_.push_back(t1);
    flipStack_.push_back(t2);
  }

  /// Splits the edge opposite v[i] of triangle t, and the neighbour across it, at vertex p (on
  /// the edge, or for a Steiner vertex strictly inside the two triangles). A constrained edge
  /// stays constrained in both halves.
  void splitEdge(std::uint32_t t, int i, std::uint32_t p) {
    const std::uint32_t u = tris_[t].n[i];
    const int j = edgeIndexTo(u, t);
    if (j < 0) return fail("asymmetric neighbours");
    const Triangle ot = tris_[t], ou = tris_[u];
    const std::uint32_t x = ot.v[i], a = ot.v[next3(i)], b = ot.v[prev3(i)], y = ou.v[j];
    const bool c = ot.constrained[i];
    const std::uint32_t t2 = newTriangle(), u2 = newTriangle();
    // t = (x, a, b) and u = (y, b, a) become t (x, a, p), t2 (x, p, b), u (y, b, p), u2 (y, p, a).
    set(t, {x, a, p}, {u2, t2, ot.n[prev3(i)]}, {c, false, ot.constrained[prev3(i)]});
    set(t2, {x, p, b}, {u, ot.n[next3(i)], t}, {c, ot.constrained[next3(i)], false});
    set(u, {y, b, p}, {t2, u2, ou.n[prev3(j)]}, {c, false, ou.constrained[prev3(j)]});
    set(u2, {y, p, a}, {t, ou.n[next3(j)], u}, {c, ou.constrained[next3(j)], false});
    replaceNeighbour(ot.n[next3(i)], t, t2);
    replaceNeighbour(ou.n[next3(j)], u, u2);
    for (const std::uint32_t s : {t, t2, u, u2}) flipStack_.push_back(s);
  }

  /// Flips the edge opposite p = v[i] of triangle t: t (p, a, b) and its neighbour u (d, b, a)
  /// become t (p, a, d) and u (p, d, b).
  void flip(std::uint32_t t, int i) {
    const std::uint32_t u = tris_[t].n[i];
    const int j = edgeIndexTo(u, t);
    if (j < 0) return fail("asymmetric neighbours");
    const Triangle ot = tris_[t], ou = tris_[u];
    const std::uint32_t p = ot.v[i], a = ot.v[next3(i)], b = ot.v[prev3(i)], d = ou.v[j];
    set(t, {p, a, d}, {ou.n[next3(j)], u, ot.n[prev3(i)]}, {ou.constrained[next3(j)], false, ot.constrained[prev3(i)]});
    set(u, {p, d, b}, {ou.n[prev3(j)], ot.n[next3(i)], t}, {ou.constrained[prev3(j)], ot.constrained[next3(i)], false});
    replaceNeighbour(ou.n[next3(j)], u, t);
    replaceNeighbour(ot.n[next3(i)], t, u);
  }

  /// Lawson flips around the new vertex p: every triangle on the stack holds p; its edge opposite
  /// p is flipped when unconstrained and p lies inside the circumcircle beyond it.
  void legalize(std::uint32_t p) {
    const CdtPoint pp = at(p);
    std::size_t flips = 0;
    while (!flipStack_.empty() && ok()) {
      const std::uint32_t t = flipStack_.back();
      flipStack_.pop_back();
      const int i = indexOf(tris_[t], p);
      if (i < 0 || tris_[t].constrained[i]) continue;
      const std::uint32_t u = tris_[t].n[i];
      if (!encroaches(u, pp)) continue;
      if (++flips > 8 * tris_.size() + 64) return fail("Lawson flips do not end");
      flip(t, i);
      flipStack_.push_back(t);
      flipStack_.push_back(u);
    }
    flipStack_.clear();
  }

  // ---- constraints (step 4) ----

  struct Piece {
    std::uint32_t from, to;
  };

  void insertConstraint(std::uint32_t k, std::uint32_t a, std::uint32_t b) {
    if (a == b) return;  // zero length: empty chain
    chains_[k].push_back(a);
    pieces_.clear();
    pieces_.push_back({a, b});
    while (!pieces_.empty() && ok()) {
      if (workLeft_-- == 0) return fail("constraint insertion does not end");
      const Piece piece = pieces_.back();
      pieces_.pop_back();
      insertPiece(k, piece.from, piece.to);
    }
  }

  /// The piece u -> w of constraint k: which way w lies from u, then the walk.
  void insertPiece(std::uint32_t k, std::uint32_t u, std::uint32_t w) {
    const CdtPoint pu = at(u), pw = at(w);
    const std::uint32_t first = vertexTriangle_[u];
    std::uint32_t t = first;
    for (std::size_t steps = 0; steps <= tris_.size(); ++steps) {
      const Triangle& tri = tris_[t];
      const int i = indexOf(tri, u);
      if (i < 0) return fail("vertex triangle does not hold its vertex");
      const std::uint32_t a = tri.v[next3(i)], b = tri.v[prev3(i)];  // (u, a, b) counterclockwise
      if (a == w) return completePiece(k, t, prev3(i));
      if (b == w) return completePiece(k, t, next3(i));
      if (a != kInfinite && b != kInfinite) {
        const int oa = orient2d(pu, at(a), pw), ob = orient2d(pu, at(b), pw);
        if (oa == 0 && ob < 0) return splitPieceAt(u, a, w);  // a lies on the segment
        if (ob == 0 && oa > 0) return splitPieceAt(u, b, w);
        if (oa > 0 && ob < 0) return walk(k, t, i, u, w);  // the segment crosses the edge (a, b)
      }
      t = tri.n[next3(i)];  // the next triangle counterclockwise around u
      if (t == first) break;
    }
    fail("no triangle around a vertex faces its constraint");
  }

  void splitPieceAt(std::uint32_t u, std::uint32_t via, std::uint32_t w) {
    pieces_.push_back({via, w});
    pieces_.push_back({u, via});
  }

  /// The edge opposite v[e] of triangle t is now (part of) constraint k: marked on both sides,
  /// owned by k, appended to k's chain.
  void completePiece(std::uint32_t k, std::uint32_t t, int e) {
    const std::uint32_t nb = tris_[t].n[e];
    const int j = edgeIndexTo(nb, t);
    if (j < 0) return fail("asymmetric neighbours");
    tris_[t].constrained[e] = true;
    tris_[nb].constrained[j] = true;
    const std::uint32_t from = tris_[t].v[next3(e)], to = tris_[t].v[prev3(e)];
    const std::uint32_t end = chains_[k].back() == from ? to : from;
    std::vector<std::uint32_t>& owners = owners_[edgeKey(from, to)];
    if (std::find(owners.begin(), owners.end(), k) == owners.end()) owners.push_back(k);
    chains_[k].push_back(end);
  }

  /// Walks from u towards w starting in triangle t0 = (u, a, b) (u = v[iu]), whose edge (a, b)
  /// the segment crosses, collecting the crossed triangles and the vertices left and right of the
  /// segment, until it reaches w or a vertex exactly on the segment.
  void walk(std::uint32_t k, std::uint32_t t0, int iu, std::uint32_t u, std::uint32_t w) {
    const CdtPoint pu = at(u), pw = at(w);
    cavity_.assign(1, t0);
    std::uint32_t right = tris_[t0].v[next3(iu)], left = tris_[t0].v[prev3(iu)];
    rightChain_.assign(1, right);
    leftChain_.assign(1, left);
    std::uint32_t cur = t0;
    int e = iu;  // the crossed edge of cur is opposite v[e]
    std::uint32_t end = kNone;
    for (std::size_t steps = 0; steps <= tris_.size(); ++steps) {
      if (tris_[cur].constrained[e]) return splitAtCrossing(cur, e, u, w);
      const std::uint32_t next = tris_[cur].n[e];
      const int j = edgeIndexTo(next, cur);
      if (j < 0 || isGhost(tris_[next])) return fail("a constraint walk left the triangulation");
      const std::uint32_t c = tris_[next].v[j];
      cavity_.push_back(next);
      const int side = orient2d(pu, pw, at(c));
      if (side == 0) {  // w itself, or a vertex exactly on the segment
        end = c;
        break;
      }
      if (side > 0) {
        leftChain_.push_back(c);
        e = indexOf(tris_[next], left);  // the next crossed edge is (right, c)
        left = c;
      } else {
        rightChain_.push_back(c);
        e = indexOf(tris_[next], right);  // (c, left)
        right = c;
      }
      cur = next;
    }
    if (end == kNone) return fail("a constraint walk does not end");
    retriangulate(u, end);
    if (!ok()) return;
    // The new edge u -> end lies in the triangle (u, end, c) of the left polygon.
    for (const std::uint32_t t : cavity_) {
      const int iu2 = indexOf(tris_[t], u), ie = indexOf(tris_[t], end);
      if (iu2 >= 0 && ie == next3(iu2)) {
        if (end != w) pieces_.push_back({end, w});
        return completePiece(k, t, prev3(iu2));
      }
    }
    fail("the recovered constraint edge is missing");
  }

  /// Replaces the cavity's triangles by the constrained Delaunay triangulations of the pseudo-
  /// polygons left and right of the new edge (u, end), in the same triangle slots.
  void retriangulate(std::uint32_t u, std::uint32_t end) {
    // The cavity's boundary: each edge whose neighbour is outside the cavity, with that neighbour.
    for (const std::uint32_t t : cavity_) inCavity(t) = 1;
    boundary_.clear();
    for (const std::uint32_t t : cavity_) {
      const Triangle& tri = tris_[t];
      for (int k = 0; k < 3; ++k) {
        const std::uint32_t outer = tri.n[k];
        if (inCavity(outer)) continue;
        const int outerIndex = edgeIndexTo(outer, t);
        if (outerIndex < 0) {
          for (const std::uint32_t c : cavity_) inCavity(c) = 0;
          return fail("asymmetric neighbours");
        }
        boundary_.push_back({halfEdgeKey(tri.v[next3(k)], tri.v[prev3(k)]), outer, outerIndex, tri.constrained[k]});
      }
    }
    for (const std::uint32_t t : cavity_) inCavity(t) = 0;
    std::sort(boundary_.begin(), boundary_.end(), [](const Boundary& x, const Boundary& y) { return x.key < y.key; });

    newTriangles_.clear();
    triangulatePseudoPolygon(u, end, leftChain_);
    std::reverse(rightChain_.begin(), rightChain_.end());
    triangulatePseudoPolygon(end, u, rightChain_);
    if (!ok()) return;
    if (newTriangles_.size() != cavity_.size()) return fail("pseudo-polygons do not fill the cavity");

    // Link: a half-edge of a new triangle is either on the boundary or the twin of another's.
    halfEdges_.clear();
    for (std::uint32_t s = 0; s < newTriangles_.size(); ++s)
      for (int k = 0; k < 3; ++k) {
        const auto& v = newTriangles_[s];
        halfEdges_.push_back({halfEdgeKey(v[next3(k)], v[prev3(k)]), cavity_[s], k});
      }
    std::sort(halfEdges_.begin(), halfEdges_.end(), [](const HalfEdge& x, const HalfEdge& y) { return x.key < y.key; });
    for (std::uint32_t s = 0; s < newTriangles_.size(); ++s) {
      const auto& v = newTriangles_[s];
      Triangle tri;
      tri.v = v;
      for (int k = 0; k < 3; ++k) {
        const std::uint32_t from = v[next3(k)], to = v[prev3(k)];
        const auto b = std::lower_bound(boundary_.begin(), boundary_.end(), halfEdgeKey(from, to),
                                        [](const Boundary& x, std::uint64_t key) { return x.key < key; });
        if (b != boundary_.end() && b->key == halfEdgeKey(from, to)) {
          tri.n[k] = b->outer;
          tri.constrained[k] = b->constrained;
          tris_[b->outer].n[b->outerIndex] = cavity_[s];
          continue;
        }
        const auto twin = std::lower_bound(halfEdges_.begin(), halfEdges_.end(), halfEdgeKey(to, from),
                                           [](const HalfEdge& x, std::uint64_t key) { return x.key < key; });
        if (twin == halfEdges_.end() || twin->key != halfEdgeKey(to, from)) return fail("unmatched cavity edge");
        tri.n[k] = twin->triangle;
      }
      set(cavity_[s], tri.v, tri.n, tri.constrained);
    }
  }

  /// Anglada's triangulation of the pseudo-polygon: `chain` (left of a -> b, in order from a to
  /// b) closed by the edge (a, b). The vertex c of the chain whose circle through a and b holds no
  /// other chain vertex makes the triangle (a, b, c); the sub-chains before and after c are
  /// triangulated against (a, c) and (c, b) the same way (a task stack, not recursion).
  void triangulatePseudoPolygon(std::uint32_t a, std::uint32_t b, const std::vector<std::uint32_t>& chain) {
    tasks_.clear();
    tasks_.push_back({a, b, 0, static_cast<std::uint32_t>(chain.size())});
    while (!tasks_.empty()) {
      const Task task = tasks_.back();
      tasks_.pop_back();
      if (task.begin == task.end) continue;
      const CdtPoint pa = at(task.a), pb = at(task.b);
      std::uint32_t c = task.begin;
      for (std::uint32_t i = task.begin + 1; i < task.end; ++i)
        if (incircle(pa, pb, at(chain[c]), at(chain[i])) > 0) c = i;
      if (orient2d(pa, pb, at(chain[c])) <= 0) return fail("a pseudo-polygon triangle is not counterclockwise");
      newTriangles_.push_back({task.a, task.b, chain[c]});
      tasks_.push_back({task.a, chain[c], task.begin, c});
      tasks_.push_back({chain[c], task.b, c + 1, task.end});
    }
  }

  /// The walk from u to w met the constrained edge opposite v[e] of triangle cur: split it (and
  /// its owners' chains) at a Steiner vertex where the two cross, or route the piece through the
  /// nearer end of that edge when the rounded crossing does not lie inside the two triangles.
  void splitAtCrossing(std::uint32_t cur, int e, std::uint32_t u, std::uint32_t w) {
    const Triangle& tri = tris_[cur];
    const std::uint32_t x = tri.v[e], c = tri.v[next3(e)], d = tri.v[prev3(e)];
    const std::uint32_t nb = tri.n[e];
    const int j = edgeIndexTo(nb, cur);
    if (j < 0 || isGhost(tris_[nb])) return fail("a crossed constraint has no triangle beyond it");
    const std::uint32_t y = tris_[nb].v[j];
    const CdtPoint pu = at(u), pw = at(w), pc = at(c), pd = at(d), px = at(x), py = at(y);
    // The four triangles (x, c, s), (x, s, d), (y, d, s), (y, s, c) must all be counterclockwise.
    auto fits = [&](CdtPoint s) {
      return std::isfinite(s.x) && std::isfinite(s.y) && orient2d(px, pc, s) > 0 && orient2d(px, s, pd) > 0 &&
             orient2d(py, pd, s) > 0 && orient2d(py, s, pc) > 0;
    };
    auto along = [&](double oc, double od) {  // the point of (c, d) where the segment's line crosses it
      const double f = oc / (oc - od);
      return CdtPoint{pc.x + f * (pd.x - pc.x), pc.y + f * (pd.y - pc.y)};
    };
    auto cross = [](CdtPoint o, CdtPoint p, CdtPoint q) {
      return (p.x - o.x) * (q.y - o.y) - (p.y - o.y) * (q.x - o.x);
    };
    CdtPoint s = along(cross(pu, pw, pc), cross(pu, pw, pd));
    if (!fits(s)) s = along(orient2dValue(pu, pw, pc), orient2dValue(pu, pw, pd));
    std::uint32_t via = kNone;
    if (withinUlps(s, pc)) {  // the crossing is (up to rounding) an end of the crossed edge
      via = c;
    } else if (withinUlps(s, pd)) {
      via = d;
    } else if (fits(s)) {
      via = addVertex(s);
      splitOwners(c, d, via);
      splitEdge(cur, e, via);
      legalize(via);
    } else {
      const double dc = std::hypot(s.x - pc.x, s.y - pc.y), dd = std::hypot(s.x - pd.x, s.y - pd.y);
      via = dd < dc ? d : c;
    }
    splitPieceAt(u, via, w);
  }

  /// Whether s and q differ by at most kSnapUlps units in the last place in each coordinate: a
  /// crossing that close to a vertex is taken to be that vertex rather than a sliver beside it.
  static bool withinUlps(CdtPoint s, CdtPoint q) {
    constexpr double kSnapUlps = 4;
    auto close = [](double a, double b) {
      const double m = std::max(std::fabs(a), std::fabs(b));
      return std::fabs(a - b) <= kSnapUlps * (std::nextafter(m, std::numeric_limits<double>::infinity()) - m);
    };
    return close(s.x, q.x) && close(s.y, q.y);
  }

  /// The constrained edge (c, d) is split at vertex s: every constraint owning it gets s between c
  /// and d in its chain and owns (c, s) and (s, d) instead.
  void splitOwners(std::uint32_t c, std::uint32_t d, std::uint32_t s) {
    const auto it = owners_.find(edgeKey(c, d));
    if (it == owners_.end()) return fail("a constrained edge has no owner");
    std::vector<std::uint32_t> owners = std::move(it->second);
    owners_.erase(it);
    for (const std::uint32_t k : owners) {
      auto& chain = chains_[k];
      for (std::size_t i = 0; i + 1 < chain.size(); ++i) {
        if ((chain[i] == c && chain[i + 1] == d) || (chain[i] == d && chain[i + 1] == c)) {
          chain.insert(chain.begin() + static_cast<std::ptrdiff_t>(i) + 1, s);
          break;
        }
      }
    }
    owners_[edgeKey(c, s)] = owners;
    owners_[edgeKey(s, d)] = std::move(owners);
  }

  std::uint8_t& inCavity(std::uint32_t t) {
    if (cavityMark_.size() < tris_.size()) cavityMark_.resize(tris_.size(), 0);
    return cavityMark_[t];
  }

  struct Boundary {
    std::uint64_t key;  ///< halfEdgeKey as the cavity triangle runs it
    std::uint32_t outer;
    int outerIndex;
    bool constrained;
  };
  struct HalfEdge {
    std::uint64_t key;
    std::uint32_t triangle;
    int index;
  };
  struct Task {
    std::uint32_t a, b, begin, end;
  };

  std::span<const CdtPoint> points_;
  std::span<const std::array<std::uint32_t, 2>> constraints_;
  std::string error_;
  std::vector<CdtPoint> pos_;
  std::vector<Triangle> tris_;
  std::vector<std::uint32_t> vertexTriangle_;
  std::vector<std::uint32_t> pointVertex_;
  std::uint32_t pointVertexCount_ = 0;
  std::vector<std::uint32_t> flipStack_;
  // constraints
  std::vector<std::vector<std::uint32_t>> chains_;
  std::unordered_map<std::uint64_t, std::vector<std::uint32_t>> owners_;
  std::vector<Piece> pieces_;
  std::size_t workLeft_ = 0;
  std::vector<std::uint32_t> cavity_, leftChain_, rightChain_;
  std::vector<std::uint8_t> cavityMark_;
  std::vector<Boundary> boundary_;
  std::vector<HalfEdge> halfEdges_;
  std::vector<std::array<std::uint32_t, 3>> newTriangles_;
  std::vector<Task> tasks_;
};

Result<CdtMesh> triangulate(std::span<const CdtPoint> points,
                            std::span<const std::array<std::uint32_t, 2>> constraints) {
  Result<CdtMesh> result;
  const std::vector<std::uint32_t> order = hilbertOrder(points);
  // The first triangle: the first point, the first point distinct from it, the first point off
  // their line.
  std::size_t second = 0, third = 0;
  while (second < order.size() && samePoint(points[order[second]], points[order[0]])) ++second;
  if (second < order.size()) {
    third = second + 1;
    while (third < order.size() && orient2d(points[order[0]], points[order[second]], points[order[third]]) == 0)
      ++third;
  }
  if (second >= order.size() || third >= order.size()) {
    result.value = collinearMesh(points, constraints);
    return result;
  }
  std::array<std::size_t, 3> first = {0, second, third};
  if (orient2d(points[order[0]], points[order[second]], points[order[third]]) < 0) std::swap(first[1], first[2]);
  Triangulator triangulator(points, constraints);
  triangulator.run(order, first);
  if (!triangulator.ok()) return Result<CdtMesh>::failure(triangulator.error());
  result.value = triangulator.mesh();
  return result;
}

}  // namespace

Result<CdtMesh> buildConstrainedDelaunay(std::span<const CdtPoint> points,
                                         std::span<const std::array<std::uint32_t, 2>> constraints) {
  if (points.size() >= (std::size_t{1} << 31)) return Result<CdtMesh>::failure("cdt: too many points");
  for (std::size_t i = 0; i < points.size(); ++i) {
    if (!std::isfinite(points[i].x) || !std::isfinite(points[i].y)) {
      return Result<CdtMesh>::failure("cdt: point " + std::to_string(i) + " is not finite");
    }
    if (std::fabs(points[i].x) > kMaxCoordinate || std::fabs(points[i].y) > kMaxCoordinate) {
      return Result<CdtMesh>::failure("cdt: point " + std::to_string(i) +
                                      " has a coordinate beyond 2^200, outside the exact predicates' range");
    }
  }
  for (std::size_t k = 0; k < constraints.size(); ++k) {
    if (constraints[k][0] >= points.size() || constraints[k][1] >= points.size()) {
      return Result<CdtMesh>::failure("cdt: constraint " + std::to_string(k) + " has an index out of range");
    }
  }
  try {
    return triangulate(points, constraints);
  } catch (const std::bad_alloc&) {
    return Result<CdtMesh>::failure("cdt: out of memory");
  } catch (const std::exception& e) {  // std::length_error from a vector: no other exception is thrown here
    return Result<CdtMesh>::failure(std::string("cdt: ") + e.what());
  }
}

}  // namespace clearroute::detail
