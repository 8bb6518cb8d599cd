#include "simplify_mesh.h"

#include <OpenMesh/Core/Mesh/TriMesh_ArrayKernelT.hh>
#include <OpenMesh/Tools/Decimater/DecimaterT.hh>
#include <OpenMesh/Tools/Decimater/ModQuadricT.hh>
#include <meshoptimizer.h>

#include <algorithm>
#include <cmath>

namespace clearroute::bake {
namespace {

// The simplifiers bound a 3D quadric distance, which on Andorra's level-1 and level-2 grids gave
// 2 to 3 times its value vertically (docs/design/lod.md): the first try asks for a quarter of the
// stated bound, so that one try nearly always holds; each failed try halves it again, and after
// kRetries the regular grid is kept.
constexpr double kFirstBoundFactor = 0.25;
constexpr int kRetries = 4;

double upOf(const GridMesh& g, std::uint32_t v) {
  const float* p = &g.positions[static_cast<std::size_t>(v) * 3];
  return g.up[0] * p[0] + g.up[1] * p[1] + g.up[2] * p[2];
}

std::vector<std::uint32_t> meshoptSimplify(const GridMesh& g, double boundM) {
  const std::size_t n = static_cast<std::size_t>(g.width) * static_cast<std::size_t>(g.height);
  const float scale = meshopt_simplifyScale(g.positions.data(), n, 3 * sizeof(float));
  std::vector<std::uint32_t> out(g.indices.size());
  float achieved = 0;
  const std::size_t count =
      meshopt_simplify(out.data(), g.indices.data(), g.indices.size(), g.positions.data(), n, 3 * sizeof(float), 0,
                       static_cast<float>(boundM / scale), meshopt_SimplifyLockBorder, &achieved);
  out.resize(count);
  return out;
}

struct DoubleTraits : OpenMesh::DefaultTraits {
  using Point = OpenMesh::Vec3d;
  using Normal = OpenMesh::Vec3d;
};
using OmMesh = OpenMesh::TriMesh_ArrayKernelT<DoubleTraits>;

std::vector<std::uint32_t> openMeshSimplify(const GridMesh& g, double boundM) {
  OmMesh mesh;
  mesh.request_vertex_status();
  mesh.request_edge_status();
  mesh.request_face_status();
  // Only the points the triangles use, in grid order; `source` maps a vertex back to its point.
  std::vector<int> vertexOf(static_cast<std::size_t>(g.width) * static_cast<std::size_t>(g.height), -1);
  std::vector<std::uint32_t> source;
  for (const std::uint32_t v : g.indices) vertexOf[v] = 0;
  for (std::size_t v = 0; v < vertexOf.size(); ++v) {
    if (vertexOf[v] < 0) continue;
    const float* p = &g.positions[v * 3];
    vertexOf[v] = mesh.add_vertex(OmMesh::Point(p[0], p[1], p[2])).idx();
    source.push_back(static_cast<std::uint32_t>(v));
  }
  for (std::size_t t = 0; t + 2 < g.indices.size(); t += 3)
    mesh.add_face(OmMesh::VertexHandle(vertexOf[g.indices[t]]), OmMesh::VertexHandle(vertexOf[g.indices[t + 1]]),
                  OmMesh::VertexHandle(vertexOf[g.indices[t + 2]]));
  for (const auto vh : mesh.vertices())
    if (mesh.is_boundary(vh)) mesh.status(vh).set_locked(true);

  // Quadrics order the collapses and refuse those above the bound. OpenMesh's quadrics are
  // weighted by face area, so the bound on the squared distance is scaled by the area around a
  // vertex (six triangles of the grid's mean triangle area); the vertical check in simplifyGrid
  // has the last word.
  double area = 0;
  for (const auto fh : mesh.faces()) area += mesh.calc_face_area(fh);
  area /= static_cast<double>(std::max<std::size_t>(1, mesh.n_faces()));
  OpenMesh::Decimater::DecimaterT<OmMesh> decimater(mesh);
  OpenMesh::Decimater::ModQuadricT<OmMesh>::Handle quadric;
  decimater.add(quadric);
  decimater.module(quadric).set_max_err(boundM * boundM * 6 * area, false);
  if (!decimater.initialize()) return {g.indices.begin(), g.indices.end()};
  decimater.decimate();
  std::vector<std::uint32_t> out;
  for (const auto fh : mesh.faces()) {
    if (mesh.status(fh).deleted()) continue;
    for (const auto vh : mesh.fv_range(fh)) out.push_back(source[static_cast<std::size_t>(vh.idx())]);
  }
  return out;
}

}  // namespace

double maxVerticalError(const GridMesh& g, std::span<const std::uint32_t> triangles) {
  const int w = g.width;
  double worst = 0;
  for (std::size_t t = 0; t + 2 < triangles.size(); t += 3) {
    const std::uint32_t a = triangles[t], b = triangles[t + 1], c = triangles[t + 2];
    const int ai = static_cast<int>(a) % w, aj = static_cast<int>(a) / w;
    const int bi = static_cast<int>(b) % w, bj = static_cast<int>(b) / w;
    const int ci = static_cast<int>(c) % w, cj = static_cast<int>(c) / w;
    const long det = long(bi - ai) * (cj - aj) - long(ci - ai) * (bj - aj);
    if (det == 0) continue;
    const double ua = upOf(g, a), ub = upOf(g, b), uc = upOf(g, c);
    for (int j = std::min({aj, bj, cj}); j <= std::max({aj, bj, cj}); ++j)
      for (int i = std::min({ai, bi, ci}); i <= std::max({ai, bi, ci}); ++i) {
        const long wb = long(i - ai) * (cj - aj) - long(ci - ai) * (j - aj);
        const long wc = long(bi - ai) * (j - aj) - long(i - ai) * (bj - aj);
        const bool inside = det > 0 ? (wb >= 0 && wc >= 0 && wb + wc <= det) : (wb <= 0 && wc <= 0 && wb + wc >= det);
        const auto p = static_cast<std::uint32_t>(j * w + i);
        if (!inside || !g.valid[p]) continue;
        const double lb = double(wb) / double(det), lc = double(wc) / double(det);
        const double surface = ua + lb * (ub - ua) + lc * (uc - ua);
        worst = std::max(worst, std::abs(surface - upOf(g, p)));
      }
  }
  return worst;
}

SimplifiedGrid simplifyGrid(const GridMesh& grid, SimplifyMethod method, double maxErrorM) {
  auto regular = [&] {
    std::vector<std::uint32_t> triangles(grid.indices.begin(), grid.indices.end());
    const double errorM = maxVerticalError(grid, triangles);
    return SimplifiedGrid{std::move(triangles), errorM};
  };
  if (method == SimplifyMethod::Grid || grid.indices.empty() || !(maxErrorM > 0)) return regular();
  double bound = maxErrorM * kFirstBoundFactor;
  for (int attempt = 0; attempt <= kRetries; ++attempt, bound *= 0.5) {
    std::vector<std::uint32_t> simplified =
        method == SimplifyMethod::Meshopt ? meshoptSimplify(grid, bound) : openMeshSimplify(grid, bound);
    if (simplified.empty()) continue;
    const double errorM = maxVerticalError(grid, simplified);
    if (errorM <= maxErrorM) return {std::move(simplified), errorM};
  }
  return regular();
}

}  // namespace clearroute::bake
