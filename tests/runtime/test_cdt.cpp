// Our constrained Delaunay triangulation (runtime/src/deform/cdt.h) against CGAL's
// (tests/support/cdt_cgal.h):
//   - hand-solved small cases (a square, a square with its centre, a crossing) and bad input;
//   - 10,000 random configurations in general position (points alone, with non-crossing and with
//     crossing constraints): the same triangles as CGAL (canonical lists: each triangle as its
//     sorted vertex positions, the list sorted; Steiner vertices matched to within rounding), the
//     same edges and chains, and a valid CDT;
//   - degenerate inputs (cocircular, collinear and repeated points, crossing and overlapping
//     constraints, constraints through vertices): both ours and CGAL's are valid CDTs;
//   - CdtAndorra: every keyframe of Andorra route 1 (the arrangement inputs the drive makes):
//     the same triangles as CGAL (run by ctest as andorra_cdt_keyframes on the bake fixture).
// A valid CDT here (cdtProblems): the input points are vertices (equal points one vertex), every
// face counterclockwise (CGAL's exact orientation), every edge in one or two faces and listed
// once, faces covering the convex hull once (their areas sum to the hull's area, CGAL's hull),
// Euler's formula, every constraint a chain of edges from its first to its second point through
// every input point exactly on it, and every unconstrained interior edge locally Delaunay (CGAL's
// exact incircle: the opposite vertex not strictly inside the circumcircle).
#include "deform/arrangement_input.h"
#include "deform/cdt.h"

#include "cdt_cgal.h"
#include "route_keyframes.h"
#include "test_support.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <map>
#include <numbers>
#include <random>
#include <set>
#include <string>
#include <vector>

using clearroute::detail::buildConstrainedDelaunay;
using clearroute::detail::CdtMesh;
using clearroute::detail::CdtPoint;
using clearroute::test::cgalConstrainedDelaunay;
using clearroute::test::cgalConvexHullArea;
using clearroute::test::cgalIncircle;
using clearroute::test::cgalOrientation;

namespace {

using Constraint = std::array<std::uint32_t, 2>;

std::uint64_t key(std::uint32_t a, std::uint32_t b) {
  return (static_cast<std::uint64_t>(std::min(a, b)) << 32) | std::max(a, b);
}

double triangleArea(CdtPoint a, CdtPoint b, CdtPoint c) {
  return 0.5 * ((b.x - a.x) * (c.y - a.y) - (b.y - a.y) * (c.x - a.x));
}

// Distance from p to the segment (a, b).
double segmentDistance(CdtPoint p, CdtPoint a, CdtPoint b) {
  const double dx = b.x - a.x, dy = b.y - a.y, len2 = dx * dx + dy * dy;
  const double t = len2 > 0 ? std::clamp(((p.x - a.x) * dx + (p.y - a.y) * dy) / len2, 0.0, 1.0) : 0.0;
  return std::hypot(p.x - (a.x + t * dx), p.y - (a.y + t * dy));
}

// Whether p lies strictly inside the bounding box of (a, b) (on a flat side: on it): for p
// collinear with a and b, whether it lies on the open segment.
bool strictlyBetween(CdtPoint p, CdtPoint a, CdtPoint b) {
  const bool inX = (a.x < p.x && p.x < b.x) || (b.x < p.x && p.x < a.x);
  const bool inY = (a.y < p.y && p.y < b.y) || (b.y < p.y && p.y < a.y);
  return (a.x != b.x ? inX : p.x == a.x) && (a.y != b.y ? inY : p.y == a.y);
}

/// How strictly constraint chains are checked. Strict (ours): also no vertex twice and through
/// every input point lying exactly on the constraint. Path (CGAL's, on degenerate crossings):
/// only a path of edges from end to end near the segment; where many constraints cross within
/// rounding of an input point, CGAL's snapping of crossings routes a chain past that point and
/// back through a Steiner vertex (seen on the regular 58-gon's diagonals below).
enum class Chains { Strict, Path };

/// Every way `mesh` fails to be a valid CDT of the input (file comment); empty when valid.
/// `tolerance`: how far a chain vertex may lie from its constraint's segment (Steiner rounding).
std::vector<std::string> cdtProblems(std::span<const CdtPoint> points, std::span<const Constraint> constraints,
                                     const CdtMesh& mesh, double tolerance, Chains chains = Chains::Strict) {
  std::vector<std::string> problems;
  auto problem = [&](const std::string& p) {
    if (problems.size() < 10) problems.push_back(p);
  };
  const std::uint32_t nv = mesh.vertexCount();
  if (mesh.pointVertex.size() != points.size()) return {"pointVertex has the wrong size"};
  if (mesh.pointVertexCount > nv) return {"pointVertexCount beyond the vertices"};
  std::map<std::pair<double, double>, std::uint32_t> vertexAt;
  for (std::uint32_t v = 0; v < nv; ++v) {
    if (!vertexAt.emplace(std::pair{mesh.vertices[v].x, mesh.vertices[v].y}, v).second)
      problem("two vertices at one position");
  }
  std::vector<std::uint8_t> holdsPoint(nv, 0);
  for (std::size_t i = 0; i < points.size(); ++i) {
    const std::uint32_t v = mesh.pointVertex[i];
    if (v >= mesh.pointVertexCount) {
      problem("point " + std::to_string(i) + " on a Steiner vertex");
      continue;
    }
    if (mesh.vertices[v].x != points[i].x || mesh.vertices[v].y != points[i].y)
      problem("point " + std::to_string(i) + " moved");
    holdsPoint[v] = 1;
  }
  for (std::uint32_t v = 0; v < mesh.pointVertexCount; ++v)
    if (!holdsPoint[v]) problem("point vertex " + std::to_string(v) + " holds no point");

  // Faces and edges.
  std::map<std::uint64_t, std::vector<std::pair<std::uint32_t, int>>> facesOfEdge;  // (face, side)
  double area = 0;
  for (std::uint32_t f = 0; f < mesh.faces.size(); ++f) {
    const auto& t = mesh.faces[f];
    if (t[0] >= nv || t[1] >= nv || t[2] >= nv) return {"face index out of range"};
    if (cgalOrientation(mesh.vertices[t[0]], mesh.vertices[t[1]], mesh.vertices[t[2]]) != 1)
      problem("face " + std::to_string(f) + " is not counterclockwise");
    area += triangleArea(mesh.vertices[t[0]], mesh.vertices[t[1]], mesh.vertices[t[2]]);
    for (int k = 0; k < 3; ++k) {
      const std::uint32_t a = t[k], b = t[(k + 1) % 3];
      facesOfEdge[key(a, b)].push_back({f, a < b ? 1 : -1});
    }
  }
  std::set<std::uint64_t> listed;
  for (const auto& e : mesh.edges) {
    if (e[0] >= nv || e[1] >= nv || e[0] == e[1]) return {"bad edge"};
    if (!listed.insert(key(e[0], e[1])).second) problem("an edge listed twice");
  }
  if (!mesh.faces.empty()) {
    std::set<std::uint64_t> fromFaces;
    for (const auto& [k, fs] : facesOfEdge) {
      fromFaces.insert(k);
      if (fs.size() > 2 || (fs.size() == 2 && fs[0].second == fs[1].second)) problem("a non-manifold edge");
    }
    if (fromFaces != listed) problem("the edge list differs from the faces' edges");
    // Euler's formula for a triangulated disk: V - E + F = 1.
    const long long euler =
        static_cast<long long>(nv) - static_cast<long long>(listed.size()) + static_cast<long long>(mesh.faces.size());
    if (euler != 1) problem("Euler characteristic " + std::to_string(euler));
    const double hull = cgalConvexHullArea(mesh.vertices);
    if (std::fabs(area - hull) > 1e-9 * std::max(1.0, hull))
      problem("faces cover " + std::to_string(area) + " of the hull's " + std::to_string(hull));
  } else {
    // No faces: every vertex on one line, the edges a path.
    if (nv > 0 && listed.size() != nv - 1) problem("a collinear set needs V - 1 edges");
    for (std::uint32_t v = 2; v < nv; ++v)
      if (cgalOrientation(mesh.vertices[0], mesh.vertices[1], mesh.vertices[v]) != 0)
        problem("no faces but not collinear");
  }

  // Constraints as chains.
  if (mesh.constraintChains.size() != constraints.size()) return {"one chain per constraint expected"};
  std::set<std::uint64_t> constrained;
  for (std::size_t k = 0; k < constraints.size(); ++k) {
    const auto& chain = mesh.constraintChains[k];
    const std::uint32_t a = mesh.pointVertex[constraints[k][0]], b = mesh.pointVertex[constraints[k][1]];
    const std::string name = "constraint " + std::to_string(k);
    if (a == b) {
      if (!chain.empty()) problem(name + ": zero length but a chain");
      continue;
    }
    if (chain.size() < 2 || chain.front() != a || chain.back() != b) {
      problem(name + ": chain does not run from its first to its second point");
      continue;
    }
    const CdtPoint pa = mesh.vertices[a], pb = mesh.vertices[b];
    std::set<std::uint32_t> along(chain.begin(), chain.end());
    if (chains == Chains::Strict && along.size() != chain.size()) problem(name + ": chain repeats a vertex");
    for (std::size_t i = 0; i + 1 < chain.size(); ++i) {
      if (chain[i] >= nv || chain[i + 1] >= nv || !listed.count(key(chain[i], chain[i + 1]))) {
        problem(name + ": chain step is not an edge");
        continue;
      }
      constrained.insert(key(chain[i], chain[i + 1]));
    }
    for (const std::uint32_t v : chain)
      if (segmentDistance(mesh.vertices[v], pa, pb) > tolerance) problem(name + ": chain vertex off the segment");
    for (std::uint32_t v = 0; v < mesh.pointVertexCount && chains == Chains::Strict; ++v) {
      if (v == a || v == b || along.count(v)) continue;
      const CdtPoint p = mesh.vertices[v];
      if (strictlyBetween(p, pa, pb) && cgalOrientation(pa, pb, p) == 0) problem(name + ": misses a vertex on it");
    }
  }

  // Locally Delaunay wherever unconstrained.
  for (const auto& [k, fs] : facesOfEdge) {
    if (fs.size() != 2 || constrained.count(k)) continue;
    const auto& f = mesh.faces[fs[0].first];
    const auto& g = mesh.faces[fs[1].first];
    std::uint32_t opposite = 0;
    for (const std::uint32_t v : g)
      if (v != f[0] && v != f[1] && v != f[2]) opposite = v;
    if (cgalIncircle(mesh.vertices[f[0]], mesh.vertices[f[1]], mesh.vertices[f[2]], mesh.vertices[opposite]) > 0)
      problem("an unconstrained edge is not locally Delaunay");
  }
  return problems;
}

using CanonicalTriangle = std::array<std::pair<double, double>, 3>;

std::vector<CanonicalTriangle> canonical(const CdtMesh& mesh, const std::vector<CdtPoint>& positions) {
  std::vector<CanonicalTriangle> out;
  for (const auto& f : mesh.faces) {
    CanonicalTriangle t;
    for (int k = 0; k < 3; ++k) t[k] = {positions[f[k]].x, positions[f[k]].y};
    std::sort(t.begin(), t.end());
    out.push_back(t);
  }
  std::sort(out.begin(), out.end());
  return out;
}

/// Compares our mesh with CGAL's: the same vertices (Steiner vertices matched to within
/// `tolerance`, then given our positions), canonical triangle lists, edge sets and chains.
/// Returns "" when equal.
std::string compareMeshes(const CdtMesh& ours, const CdtMesh& theirs, double tolerance) {
  if (ours.pointVertexCount != theirs.pointVertexCount) return "point vertex counts differ";
  if (ours.vertexCount() != theirs.vertexCount())
    return "vertex counts differ: " + std::to_string(ours.vertexCount()) + " vs CGAL's " +
           std::to_string(theirs.vertexCount());
  // Their vertex -> ours.
  std::vector<std::uint32_t> toOurs(theirs.vertexCount(), UINT32_MAX);
  for (std::size_t i = 0; i < theirs.pointVertex.size(); ++i) toOurs[theirs.pointVertex[i]] = ours.pointVertex[i];
  std::vector<std::uint8_t> taken(ours.vertexCount(), 0);
  for (std::uint32_t v = theirs.pointVertexCount; v < theirs.vertexCount(); ++v) {
    double best = tolerance;
    for (std::uint32_t w = ours.pointVertexCount; w < ours.vertexCount(); ++w) {
      const double d = std::max(std::fabs(ours.vertices[w].x - theirs.vertices[v].x),
                                std::fabs(ours.vertices[w].y - theirs.vertices[v].y));
      if (!taken[w] && d <= best) {
        best = d;
        toOurs[v] = w;
      }
    }
    if (toOurs[v] == UINT32_MAX) return "a CGAL Steiner vertex has no match";
    taken[toOurs[v]] = 1;
  }
  CdtMesh mapped = theirs;
  for (auto& f : mapped.faces)
    for (auto& v : f) v = toOurs[v];
  if (canonical(ours, ours.vertices) != canonical(mapped, ours.vertices))
    return "triangles differ (" + std::to_string(ours.faces.size()) + " vs CGAL's " +
           std::to_string(theirs.faces.size()) + " faces)";
  std::set<std::uint64_t> ourEdges, theirEdges;
  for (const auto& e : ours.edges) ourEdges.insert(key(e[0], e[1]));
  for (const auto& e : theirs.edges) theirEdges.insert(key(toOurs[e[0]], toOurs[e[1]]));
  if (ourEdges != theirEdges) return "edges differ";
  for (std::size_t k = 0; k < ours.constraintChains.size(); ++k) {
    std::vector<std::uint32_t> chain;
    for (const std::uint32_t v : theirs.constraintChains[k]) chain.push_back(toOurs[v]);
    if (chain != ours.constraintChains[k]) return "chain " + std::to_string(k) + " differs";
  }
  return "";
}

// ---- hand-solved cases ----

TEST(Cdt, SquareHasTwoTrianglesAndItsCentreFour) {
  const std::vector<CdtPoint> square = {{0, 0}, {2, 0}, {2, 1}, {0, 1.5}};
  auto res = buildConstrainedDelaunay(square, {});
  ASSERT_TRUE(res.ok()) << res.errors.joinedErrors();
  EXPECT_EQ(res.value->faces.size(), 2u);
  EXPECT_EQ(res.value->edges.size(), 5u);
  // The Delaunay diagonal of this quadrilateral is (0,0)-(2,1): (0,1.5) lies outside the circle
  // through (0,0), (2,0), (2,1) (centre (1, 0.5), radius^2 1.25: 1 + 1 = 2 > 1.25).
  std::set<std::uint64_t> edges;
  for (const auto& e : res.value->edges) edges.insert(key(e[0], e[1]));
  EXPECT_TRUE(edges.count(key(res.value->pointVertex[0], res.value->pointVertex[2])));
  EXPECT_TRUE(cdtProblems(square, {}, *res.value, 0).empty());

  std::vector<CdtPoint> withCentre = {{0, 0}, {2, 0}, {2, 2}, {0, 2}, {1, 1}};
  res = buildConstrainedDelaunay(withCentre, {});
  ASSERT_TRUE(res.ok());
  EXPECT_EQ(res.value->faces.size(), 4u);
  for (const auto& f : res.value->faces)
    EXPECT_TRUE(f[0] == res.value->pointVertex[4] || f[1] == res.value->pointVertex[4] ||
                f[2] == res.value->pointVertex[4]);
  EXPECT_TRUE(cdtProblems(withCentre, {}, *res.value, 0).empty());
}

// Two crossing diagonals of a square: one Steiner vertex at the exact centre, each chain through it.
TEST(Cdt, CrossingConstraintsMeetAtASteinerVertex) {
  const std::vector<CdtPoint> square = {{0, 0}, {4, 0}, {4, 4}, {0, 4}};
  const std::vector<Constraint> diagonals = {{0, 2}, {1, 3}};
  const auto res = buildConstrainedDelaunay(square, diagonals);
  ASSERT_TRUE(res.ok()) << res.errors.joinedErrors();
  const CdtMesh& m = *res.value;
  ASSERT_EQ(m.vertexCount(), 5u);
  EXPECT_EQ(m.pointVertexCount, 4u);
  EXPECT_EQ(m.vertices[4].x, 2.0);
  EXPECT_EQ(m.vertices[4].y, 2.0);
  EXPECT_EQ(m.faces.size(), 4u);
  EXPECT_EQ(m.constraintChains[0], (std::vector<std::uint32_t>{m.pointVertex[0], 4, m.pointVertex[2]}));
  EXPECT_EQ(m.constraintChains[1], (std::vector<std::uint32_t>{m.pointVertex[1], 4, m.pointVertex[3]}));
  EXPECT_TRUE(cdtProblems(square, diagonals, m, 1e-12).empty());
}

// A constraint forces the non-Delaunay diagonal.
TEST(Cdt, ConstraintOverridesTheDelaunayDiagonal) {
  const std::vector<CdtPoint> quad = {{0, 0}, {2, 0}, {2, 1}, {0, 1.5}};
  const std::vector<Constraint> c = {{1, 3}};
  const auto res = buildConstrainedDelaunay(quad, c);
  ASSERT_TRUE(res.ok());
  std::set<std::uint64_t> edges;
  for (const auto& e : res.value->edges) edges.insert(key(e[0], e[1]));
  EXPECT_TRUE(edges.count(key(res.value->pointVertex[1], res.value->pointVertex[3])));
  EXPECT_FALSE(edges.count(key(res.value->pointVertex[0], res.value->pointVertex[2])));
  EXPECT_TRUE(cdtProblems(quad, c, *res.value, 0).empty());
}

TEST(Cdt, BadInputIsAnError) {
  const double nan = std::nan("");
  EXPECT_FALSE(buildConstrainedDelaunay(std::vector<CdtPoint>{{0, 0}, {nan, 1}, {1, 0}}, {}).ok());
  EXPECT_FALSE(buildConstrainedDelaunay(std::vector<CdtPoint>{{0, 0}, {1e300, 1}, {1, 0}}, {}).ok());
  EXPECT_FALSE(
      buildConstrainedDelaunay(std::vector<CdtPoint>{{0, 0}, {1, 1}, {1, 0}}, std::vector<Constraint>{{0, 3}}).ok());
  const auto empty = buildConstrainedDelaunay({}, {});
  ASSERT_TRUE(empty.ok());
  EXPECT_EQ(empty.value->vertexCount(), 0u);
}

// ---- random configurations in general position, against CGAL ----

struct Config {
  std::vector<CdtPoint> points;
  std::vector<Constraint> constraints;
};

bool segmentsCross(CdtPoint a, CdtPoint b, CdtPoint c, CdtPoint d) {  // closed segments intersect
  const int o1 = cgalOrientation(a, b, c), o2 = cgalOrientation(a, b, d);
  const int o3 = cgalOrientation(c, d, a), o4 = cgalOrientation(c, d, b);
  return o1 * o2 <= 0 && o3 * o4 <= 0;
}

Config randomConfig(std::mt19937_64& rng, int kind) {
  Config c;
  const int n = 3 + static_cast<int>(rng() % 150);
  // Screen-like coordinates, sometimes far from the origin (the predicates then earn their keep).
  const double offset = rng() % 4 == 0 ? 1e7 : 0.0;
  std::uniform_real_distribution<double> ux(offset, offset + 640), uy(offset, offset + 480);
  for (int i = 0; i < n; ++i) c.points.push_back({ux(rng), uy(rng)});
  auto pick = [&] { return static_cast<std::uint32_t>(rng() % static_cast<std::uint64_t>(n)); };
  if (kind == 1) {  // non-crossing constraints (they may share end points)
    for (int tries = 0; tries < n; ++tries) {
      const Constraint s = {pick(), pick()};
      if (s[0] == s[1]) continue;
      bool ok = true;
      for (const Constraint& t : c.constraints) {
        const bool shares = s[0] == t[0] || s[0] == t[1] || s[1] == t[0] || s[1] == t[1];
        if (!shares && segmentsCross(c.points[s[0]], c.points[s[1]], c.points[t[0]], c.points[t[1]])) ok = false;
      }
      if (ok) c.constraints.push_back(s);
    }
  } else if (kind == 2) {  // crossing constraints (no repeats: a repeated constraint is degenerate)
    const int m = 1 + static_cast<int>(rng() % 12);
    std::set<std::uint64_t> used;
    for (int k = 0; k < m; ++k) {
      const Constraint s = {pick(), pick()};
      if (s[0] != s[1] && used.insert(key(s[0], s[1])).second) c.constraints.push_back(s);
    }
  }
  return c;
}

TEST(Cdt, MatchesCgalOnRandomConfigurations) {
  std::mt19937_64 rng(2006);
  int compared = 0, withSteiner = 0, steiner = 0;
  double oursMs = 0, cgalMs = 0;
  for (int trial = 0; trial < 10000; ++trial) {
    const int kind = trial % 3;  // points only, non-crossing, crossing constraints
    const Config c = randomConfig(rng, kind);
    const auto t0 = std::chrono::steady_clock::now();
    const auto ours = buildConstrainedDelaunay(c.points, c.constraints);
    const auto t1 = std::chrono::steady_clock::now();
    const auto theirs = cgalConstrainedDelaunay(c.points, c.constraints);
    const auto t2 = std::chrono::steady_clock::now();
    oursMs += std::chrono::duration<double, std::milli>(t1 - t0).count();
    cgalMs += std::chrono::duration<double, std::milli>(t2 - t1).count();
    ASSERT_TRUE(ours.ok()) << trial << ": " << ours.errors.joinedErrors();
    ASSERT_TRUE(theirs.ok()) << trial << ": " << theirs.errors.joinedErrors();
    const double tolerance = 1e-9 + 1e-12 * std::fabs(c.points[0].x);
    const std::string diff = compareMeshes(*ours.value, *theirs.value, tolerance);
    ASSERT_EQ(diff, "") << "trial " << trial << " (kind " << kind << ", " << c.points.size() << " points, "
                        << c.constraints.size() << " constraints)";
    const auto problems = cdtProblems(c.points, c.constraints, *ours.value, tolerance);
    ASSERT_TRUE(problems.empty()) << "trial " << trial << ": " << problems.front();
    ++compared;
    const std::uint32_t s = ours.value->vertexCount() - ours.value->pointVertexCount;
    withSteiner += s > 0 ? 1 : 0;
    steiner += static_cast<int>(s);
  }
  std::printf("%d configurations equal to CGAL's (%d with %d Steiner vertices); ours %.0f ms, CGAL %.0f ms\n", compared,
              withSteiner, steiner, oursMs, cgalMs);
  EXPECT_EQ(compared, 10000);
  EXPECT_GT(withSteiner, 1000);
}

// ---- degenerate inputs: both valid CDTs ----

void expectBothValid(const Config& c, double tolerance, const std::string& name, Chains cgalChains = Chains::Strict) {
  const auto ours = buildConstrainedDelaunay(c.points, c.constraints);
  ASSERT_TRUE(ours.ok()) << name << ": " << ours.errors.joinedErrors();
  const auto theirs = cgalConstrainedDelaunay(c.points, c.constraints);
  ASSERT_TRUE(theirs.ok()) << name << ": " << theirs.errors.joinedErrors();
  for (const auto* m : {&*ours.value, &*theirs.value}) {
    const bool isOurs = m == &*ours.value;
    const auto problems = cdtProblems(c.points, c.constraints, *m, tolerance, isOurs ? Chains::Strict : cgalChains);
    EXPECT_TRUE(problems.empty()) << name << (isOurs ? " (ours): " : " (CGAL's): ")
                                  << (problems.empty() ? "" : problems.front());
  }
}

TEST(Cdt, CocircularPointsGiveValidTriangulations) {
  for (int n = 3; n <= 64; n += 5) {  // a regular polygon (rounded: nearly cocircular) with its centre
    Config c;
    c.points.push_back({320, 240});
    for (int k = 0; k < n; ++k)
      c.points.push_back(
          {320 + 100 * std::cos(2 * std::numbers::pi * k / n), 240 + 100 * std::sin(2 * std::numbers::pi * k / n)});
    expectBothValid(c, 1e-9, "regular " + std::to_string(n) + "-gon");
    for (int k = 1; k + n / 2 <= n; ++k)  // diagonals across (crossing near the centre)
      c.constraints.push_back({static_cast<std::uint32_t>(k), static_cast<std::uint32_t>(k + n / 2)});
    expectBothValid(c, 1e-9, "regular " + std::to_string(n) + "-gon with diagonals", Chains::Path);
  }
  // Exactly cocircular: the lattice points of x^2 + y^2 = 65^2, and its centre.
  Config lattice;
  lattice.points.push_back({0, 0});
  for (int x = -65; x <= 65; ++x)
    for (int y = -65; y <= 65; ++y)
      if (x * x + y * y == 65 * 65) lattice.points.push_back({static_cast<double>(x), static_cast<double>(y)});
  ASSERT_GT(lattice.points.size(), 30u);
  expectBothValid(lattice, 0, "lattice circle");
  // A square grid: every cell's four corners are cocircular.
  Config grid;
  for (int j = 0; j < 12; ++j)
    for (int i = 0; i < 12; ++i) grid.points.push_back({i * 8.0, j * 8.0});
  expectBothValid(grid, 0, "square grid");
}

// Configurations where plain floating-point predicates give inconsistent answers (a walk may
// loop, a flip may fold): points on a grid of neighbouring doubles beside a line (Kettner et
// al.'s example), with constraints across it, and the exactly cocircular lattice circle far from
// the origin (2^27), where the incircle terms lose their low bits.
TEST(Cdt, NearDegenerateClustersNeedExactPredicates) {
  Config ulpGrid;
  ulpGrid.points = {{12, 12}, {24, 24}, {-3, 9}, {30, -2}};
  double x = 0.5;
  for (int i = 0; i < 12; ++i, x = std::nextafter(x, 1.0)) {
    double y = 0.5;
    for (int j = 0; j < 12; ++j, y = std::nextafter(y, 1.0)) ulpGrid.points.push_back({x, y});
  }
  expectBothValid(ulpGrid, 1e-12, "ulp grid");
  ulpGrid.constraints = {{2, 3}, {0, 2}, {1, 3}, {2, 4 + 143}, {3, 4 + 5}};
  expectBothValid(ulpGrid, 1e-12, "ulp grid with constraints", Chains::Path);

  Config farCircle;
  const double base = 0x1p27;
  const int r = 5 * 13 * 17;
  farCircle.points.push_back({base, base});
  for (int x0 = -r; x0 <= r; ++x0) {
    const int y0 = static_cast<int>(std::lround(std::sqrt(static_cast<double>(r * r - x0 * x0))));
    if (x0 * x0 + y0 * y0 != r * r) continue;
    farCircle.points.push_back({base + x0, base + y0});
    if (y0 != 0) farCircle.points.push_back({base + x0, base - y0});
  }
  ASSERT_GT(farCircle.points.size(), 40u);
  expectBothValid(farCircle, 0, "lattice circle at 2^27");
}

TEST(Cdt, CollinearAndRepeatedPoints) {
  Config line;  // all on one line: no faces, edges in line order
  for (int k = 0; k < 20; ++k) line.points.push_back({3.0 * k, 1.5 * k});
  line.constraints = {{0, 19}, {5, 7}, {19, 3}};
  expectBothValid(line, 0, "collinear");
  const auto ours = buildConstrainedDelaunay(line.points, line.constraints);
  ASSERT_TRUE(ours.ok());
  EXPECT_TRUE(ours.value->faces.empty());
  EXPECT_EQ(ours.value->edges.size(), 19u);
  EXPECT_EQ(ours.value->constraintChains[0].size(), 20u);
  EXPECT_EQ(ours.value->constraintChains[2].size(), 17u);

  Config lineAndOne = line;  // plus one point off the line: a fan
  lineAndOne.points.push_back({10, 40});
  expectBothValid(lineAndOne, 0, "collinear plus one");

  Config twoLines;  // two parallel lines of points and a third through both
  for (int k = 0; k < 15; ++k) {
    twoLines.points.push_back({4.0 * k, 0});
    twoLines.points.push_back({4.0 * k, 10});
    twoLines.points.push_back({2.0 * k, 5});
  }
  twoLines.constraints = {{0, 42}, {1, 43}, {2, 44}};
  expectBothValid(twoLines, 0, "three lines");

  Config repeated;  // every point three times, constraints between copies, zero-length ones
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> u(0, 100);
  for (int k = 0; k < 40; ++k) {
    const CdtPoint p{u(rng), u(rng)};
    for (int r = 0; r < 3; ++r) repeated.points.push_back(p);
  }
  repeated.constraints = {{0, 1}, {0, 30}, {2, 31}, {31, 0}, {60, 90}, {61, 91}, {5, 5}};
  expectBothValid(repeated, 1e-9, "repeated points");
  const auto rep = buildConstrainedDelaunay(repeated.points, repeated.constraints);
  ASSERT_TRUE(rep.ok());
  EXPECT_EQ(rep.value->pointVertexCount, 40u);
  EXPECT_TRUE(rep.value->constraintChains[0].empty());  // both ends on one vertex
  EXPECT_TRUE(rep.value->constraintChains[6].empty());
  EXPECT_EQ(rep.value->constraintChains[2], rep.value->constraintChains[1]);  // the same two vertices
  std::vector<std::uint32_t> reversed(rep.value->constraintChains[1].rbegin(), rep.value->constraintChains[1].rend());
  EXPECT_EQ(rep.value->constraintChains[3], reversed);
}

TEST(Cdt, CrossingOverlappingAndThroughVertexConstraints) {
  // A star: eight segments through the origin, which no input point holds: one Steiner vertex.
  Config star;
  const int ends[8][2] = {{-4, -3}, {4, 3}, {-3, 4}, {3, -4}, {-5, 0}, {5, 0}, {0, -5}, {0, 5}};
  for (const auto& e : ends) star.points.push_back({static_cast<double>(e[0]), static_cast<double>(e[1])});
  star.points.push_back({1, 2});
  star.constraints = {{0, 1}, {2, 3}, {4, 5}, {6, 7}};
  expectBothValid(star, 1e-12, "star");
  const auto s = buildConstrainedDelaunay(star.points, star.constraints);
  ASSERT_TRUE(s.ok());
  ASSERT_EQ(s.value->vertexCount(), 10u);
  for (const auto& chain : s.value->constraintChains) EXPECT_EQ(chain.size(), 3u);

  // Overlapping collinear constraints and a constraint through input points.
  Config overlap;
  for (int k = 0; k < 6; ++k) overlap.points.push_back({10.0 * k, 5.0 * k});
  overlap.points.push_back({0, 40});
  overlap.points.push_back({50, -10});
  overlap.points.push_back({25, 30});
  overlap.constraints = {{0, 3}, {1, 5}, {0, 5}, {2, 4}, {6, 7}};
  expectBothValid(overlap, 1e-9, "overlapping");
  const auto o = buildConstrainedDelaunay(overlap.points, overlap.constraints);
  ASSERT_TRUE(o.ok());
  // Constraint 4 crosses the line of points between points 2 and 3 at one Steiner vertex, which
  // every constraint overlapping that stretch passes through too.
  EXPECT_EQ(o.value->vertexCount(), o.value->pointVertexCount + 1);
  EXPECT_EQ(o.value->constraintChains[4].size(), 3u);
  EXPECT_EQ(o.value->constraintChains[2].size(), 7u) << "through every point on it and the Steiner vertex";
  EXPECT_EQ(o.value->constraintChains[0].size(), 5u);

  // Dense crossings: long random constraints over random points, and nearly parallel pairs.
  std::mt19937_64 rng(7);
  for (int trial = 0; trial < 50; ++trial) {
    Config c;
    std::uniform_real_distribution<double> u(0, 640);
    for (int k = 0; k < 60; ++k) c.points.push_back({u(rng), u(rng)});
    for (int k = 0; k < 20; ++k) {
      c.points.push_back({u(rng), 0});
      c.points.push_back({u(rng), 640});
      c.constraints.push_back(
          {static_cast<std::uint32_t>(c.points.size() - 2), static_cast<std::uint32_t>(c.points.size() - 1)});
    }
    const double y = u(rng);
    c.points.push_back({0, y});
    c.points.push_back({640, y + 1e-9});
    c.points.push_back({0, y + 2e-9});
    c.points.push_back({640, y});
    const auto last = static_cast<std::uint32_t>(c.points.size());
    c.constraints.push_back({last - 4, last - 3});
    c.constraints.push_back({last - 2, last - 1});
    const auto ours = buildConstrainedDelaunay(c.points, c.constraints);
    ASSERT_TRUE(ours.ok()) << ours.errors.joinedErrors();
    const auto problems = cdtProblems(c.points, c.constraints, *ours.value, 1e-6);
    ASSERT_TRUE(problems.empty()) << "dense " << trial << ": " << problems.front();
    const auto theirs = cgalConstrainedDelaunay(c.points, c.constraints);
    ASSERT_TRUE(theirs.ok());
    EXPECT_TRUE(cdtProblems(c.points, c.constraints, *theirs.value, 1e-6, Chains::Path).empty())
        << "CGAL, dense " << trial;
  }

  // Grid diagonals: every cell's two diagonals cross at its centre (exactly representable), and
  // long diagonals pass through grid points exactly.
  Config grid;
  const int side = 8;
  for (int j = 0; j <= side; ++j)
    for (int i = 0; i <= side; ++i) grid.points.push_back({2.0 * i, 2.0 * j});
  auto at = [&](int i, int j) { return static_cast<std::uint32_t>(j * (side + 1) + i); };
  for (int j = 0; j < side; ++j)
    for (int i = 0; i < side; ++i) {
      grid.constraints.push_back({at(i, j), at(i + 1, j + 1)});
      grid.constraints.push_back({at(i + 1, j), at(i, j + 1)});
    }
  grid.constraints.push_back({at(0, 0), at(side, side)});
  grid.constraints.push_back({at(0, side), at(side, 0)});
  expectBothValid(grid, 0, "grid diagonals");
  const auto g = buildConstrainedDelaunay(grid.points, grid.constraints);
  ASSERT_TRUE(g.ok());
  EXPECT_EQ(g.value->vertexCount() - g.value->pointVertexCount, static_cast<std::uint32_t>(side * side));
  EXPECT_EQ(g.value->constraintChains.back().size(), static_cast<std::size_t>(2 * side + 1));
}

// ---- every keyframe of Andorra route 1, against CGAL ----

TEST(CdtAndorra, Route1KeyframesMatchCgal) {
  const auto routes = clearroute::test::sharedDir() / "data" / "andorra" / "routes.json";
  CLEARROUTE_REQUIRE_DATA(routes);
  const auto tiles = clearroute::test::andorraBakeDir();
  CLEARROUTE_REQUIRE_DATA(tiles / "tileset.json");
  int keyframes = 0, withSteiner = 0;
  std::size_t points = 0;
  std::vector<double> oursMs, cgalMs;
  std::vector<std::string> failures;
  const std::string error =
      clearroute::test::forEachRouteKeyframe(tiles, routes, 0, 1, [&](const clearroute::test::RouteKeyframe& key) {
        const std::vector<CdtPoint> q = clearroute::detail::arrangementCdtPoints(key.input.landmarks);
        const auto t0 = std::chrono::steady_clock::now();
        const auto ours = buildConstrainedDelaunay(q, key.input.edges);
        const auto t1 = std::chrono::steady_clock::now();
        const auto theirs = cgalConstrainedDelaunay(q, key.input.edges);
        const auto t2 = std::chrono::steady_clock::now();
        oursMs.push_back(std::chrono::duration<double, std::milli>(t1 - t0).count());
        cgalMs.push_back(std::chrono::duration<double, std::milli>(t2 - t1).count());
        ++keyframes;
        points += q.size();
        const std::string where = "keyframe " + std::to_string(key.keyframe) + " (" + std::to_string(q.size()) +
                                  " landmarks, " + std::to_string(key.input.edges.size()) + " road edges): ";
        if (!ours.ok() || !theirs.ok()) {
          failures.push_back(where + ours.errors.joinedErrors() + theirs.errors.joinedErrors());
          return;
        }
        withSteiner += ours.value->vertexCount() > ours.value->pointVertexCount ? 1 : 0;
        const std::string diff = compareMeshes(*ours.value, *theirs.value, 1e-6);
        if (!diff.empty()) failures.push_back(where + diff);
        const auto problems = cdtProblems(q, key.input.edges, *ours.value, 1e-6);
        if (!problems.empty()) failures.push_back(where + problems.front());
      });
  ASSERT_EQ(error, "");
  auto medianOf = [](std::vector<double> v) {
    std::sort(v.begin(), v.end());
    return v.empty() ? 0.0 : v[v.size() / 2];
  };
  std::printf(
      "route 1: %d keyframes, %.0f landmarks each on average, %d with Steiner vertices; median CDT %.3f ms "
      "ours, %.3f ms CGAL (wall clock in this test; bench_arrange times them properly)\n",
      keyframes, keyframes > 0 ? static_cast<double>(points) / keyframes : 0.0, withSteiner, medianOf(oursMs),
      medianOf(cgalMs));
  EXPECT_GT(keyframes, 1500);
  EXPECT_TRUE(failures.empty()) << failures.size() << " keyframes differ; first: " << failures.front();
}

}  // namespace
