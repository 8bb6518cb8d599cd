// Test oracle: CGAL's CDT and exact predicates (cdt_cgal.h). This is the implementation the
// runtime used before it had its own triangulation; the one translation unit that includes CGAL.
//
// Choices:
// - Epick with Constrained_triangulation_plus_2 and Exact_predicates_tag: the predicates are exact
//   (filtered), and constraints that cross get a Steiner vertex at the crossing instead of the
//   Intersection_of_constraints_exception a default CDT throws. The "plus" hierarchy is what tells
//   us which vertices lie along each input constraint.
// - Points are inserted in CGAL's spatial-sort order with the previous vertex as the location
//   hint, the usual way to make incremental insertion near-linear.
// - Equal points become one vertex (CGAL returns the existing vertex).
#include "cdt_cgal.h"

#include <CGAL/Constrained_Delaunay_triangulation_2.h>
#include <CGAL/Constrained_triangulation_plus_2.h>
#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/Polygon_2_algorithms.h>
#include <CGAL/Triangulation_face_base_2.h>
#include <CGAL/Triangulation_vertex_base_with_info_2.h>
#include <CGAL/convex_hull_2.h>
#include <CGAL/spatial_sort.h>

#include <algorithm>
#include <cmath>
#include <exception>
#include <iterator>
#include <numeric>
#include <string>
#include <vector>

namespace clearroute::test {
namespace {

using detail::CdtMesh;
using detail::CdtPoint;

using K = CGAL::Exact_predicates_inexact_constructions_kernel;

struct VertexInfo {
  std::int64_t id = -1;  // dense vertex id; -1 until numbered (Steiner vertices stay -1 until the end)
};

using Vb = CGAL::Triangulation_vertex_base_with_info_2<VertexInfo, K>;
using Fb = CGAL::Constrained_triangulation_face_base_2<K>;
using Tds = CGAL::Triangulation_data_structure_2<Vb, Fb>;
using Cdt = CGAL::Constrained_Delaunay_triangulation_2<K, Tds, CGAL::Exact_predicates_tag>;
using CdtPlus = CGAL::Constrained_triangulation_plus_2<Cdt>;
using Point = K::Point_2;

std::uint32_t idOf(CdtPlus::Vertex_handle v) {
  return static_cast<std::uint32_t>(v->info().id);
}

CdtMesh triangulate(std::span<const CdtPoint> points, std::span<const std::array<std::uint32_t, 2>> constraints) {
  CdtPlus cdt;
  CdtMesh mesh;
  mesh.pointVertex.assign(points.size(), 0);

  std::vector<Point> cgalPoints;
  cgalPoints.reserve(points.size());
  for (const CdtPoint& p : points) cgalPoints.emplace_back(p.x, p.y);

  // Spatially sorted insertion order over indices (so each input keeps its identity).
  std::vector<std::size_t> order(points.size());
  std::iota(order.begin(), order.end(), std::size_t{0});
  using Map = CGAL::Pointer_property_map<Point>::type;
  using SortTraits = CGAL::Spatial_sort_traits_adapter_2<K, Map>;
  CGAL::spatial_sort(order.begin(), order.end(), SortTraits(CGAL::make_property_map(cgalPoints)));

  std::vector<CdtPlus::Vertex_handle> handleOf(points.size());
  std::int64_t nextId = 0;
  CdtPlus::Face_handle hint;
  for (const std::size_t i : order) {
    CdtPlus::Vertex_handle v = cdt.insert(cgalPoints[i], hint);
    if (v->info().id < 0) {
      v->info().id = nextId++;
      mesh.vertices.push_back({cgalPoints[i].x(), cgalPoints[i].y()});
    }
    handleOf[i] = v;
    hint = v->face();
  }
  mesh.pointVertexCount = static_cast<std::uint32_t>(nextId);

  std::vector<CdtPlus::Constraint_id> ids(constraints.size());
  for (std::size_t k = 0; k < constraints.size(); ++k) {
    ids[k] = cdt.insert_constraint(handleOf[constraints[k][0]], handleOf[constraints[k][1]]);
  }

  // Number the Steiner vertices after the point vertices.
  for (auto v = cdt.finite_vertices_begin(); v != cdt.finite_vertices_end(); ++v) {
    if (v->info().id < 0) {
      v->info().id = nextId++;
      mesh.vertices.push_back({v->point().x(), v->point().y()});
    }
  }
  for (std::size_t i = 0; i < points.size(); ++i) mesh.pointVertex[i] = idOf(handleOf[i]);

  // insert_constraint returns a null id both for a zero-length constraint and for a repeat of an
  // earlier one; a repeat gets the chain of the first constraint between the same two vertices.
  mesh.constraintChains.resize(constraints.size());
  for (std::size_t k = 0; k < constraints.size(); ++k) {
    if (ids[k] != CdtPlus::Constraint_id(nullptr)) {
      for (CdtPlus::Vertex_handle v : cdt.vertices_in_constraint(ids[k])) mesh.constraintChains[k].push_back(idOf(v));
    }
  }
  for (std::size_t k = 0; k < constraints.size(); ++k) {
    if (!mesh.constraintChains[k].empty()) continue;
    const std::uint32_t a = mesh.pointVertex[constraints[k][0]], b = mesh.pointVertex[constraints[k][1]];
    if (a == b) continue;
    for (std::size_t m = 0; m < constraints.size(); ++m) {
      const auto& chain = mesh.constraintChains[m];
      if (ids[m] == CdtPlus::Constraint_id(nullptr) || chain.empty()) continue;
      if (chain.front() == a && chain.back() == b) {
        mesh.constraintChains[k] = chain;
        break;
      }
      if (chain.front() == b && chain.back() == a) {
        mesh.constraintChains[k].assign(chain.rbegin(), chain.rend());
        break;
      }
    }
  }

  if (cdt.dimension() == 2) {
    mesh.faces.reserve(cdt.number_of_faces());
    for (auto f = cdt.finite_faces_begin(); f != cdt.finite_faces_end(); ++f) {
      mesh.faces.push_back({idOf(f->vertex(0)), idOf(f->vertex(1)), idOf(f->vertex(2))});
    }
  }
  for (auto e = cdt.finite_edges_begin(); e != cdt.finite_edges_end(); ++e) {
    const CdtPlus::Face_handle f = e->first;
    const int i = e->second;
    mesh.edges.push_back({idOf(f->vertex(CdtPlus::cw(i))), idOf(f->vertex(CdtPlus::ccw(i)))});
  }
  return mesh;
}

}  // namespace

Result<CdtMesh> cgalConstrainedDelaunay(std::span<const CdtPoint> points,
                                        std::span<const std::array<std::uint32_t, 2>> constraints) {
  for (std::size_t i = 0; i < points.size(); ++i) {
    if (!std::isfinite(points[i].x) || !std::isfinite(points[i].y)) {
      return Result<CdtMesh>::failure("cgal cdt: point " + std::to_string(i) + " is not finite");
    }
  }
  for (std::size_t k = 0; k < constraints.size(); ++k) {
    if (constraints[k][0] >= points.size() || constraints[k][1] >= points.size()) {
      return Result<CdtMesh>::failure("cgal cdt: constraint " + std::to_string(k) + " has an index out of range");
    }
  }
  Result<CdtMesh> result;
  try {
    result.value = triangulate(points, constraints);
  } catch (const std::exception& e) {
    result.errors.addError(std::string("cgal cdt: CGAL failed: ") + e.what());
  }
  return result;
}

int cgalOrientation(CdtPoint a, CdtPoint b, CdtPoint c) {
  return static_cast<int>(CGAL::orientation(Point(a.x, a.y), Point(b.x, b.y), Point(c.x, c.y)));
}

int cgalIncircle(CdtPoint a, CdtPoint b, CdtPoint c, CdtPoint d) {
  return static_cast<int>(
      CGAL::side_of_oriented_circle(Point(a.x, a.y), Point(b.x, b.y), Point(c.x, c.y), Point(d.x, d.y)));
}

double cgalConvexHullArea(std::span<const CdtPoint> points) {
  std::vector<Point> in, hull;
  in.reserve(points.size());
  for (const CdtPoint& p : points) in.emplace_back(p.x, p.y);
  CGAL::convex_hull_2(in.begin(), in.end(), std::back_inserter(hull));
  if (hull.size() < 3) return 0;
  return std::fabs(CGAL::to_double(CGAL::polygon_area_2(hull.begin(), hull.end(), K())));
}

}  // namespace clearroute::test
