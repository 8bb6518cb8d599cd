// Mesh kernel: normals of analytic surfaces (central differences are exact for quadratics),
// grid topology and winding in the tile's frame, positions on its lattice, texture coordinates
// on texel centres.
#include "build_mesh.h"

#include <gtest/gtest.h>

#include <cmath>

using namespace clearroute;
using namespace clearroute::bake;

TEST(BuildMesh, NormalOfPlaneIsExact) {
  auto z = [](double x, double y) { return 3.0 + 0.5 * x - 0.25 * y; };
  const double h = 50;
  const auto n = vertexNormal(Enu{-h, 0, z(-h, 0)}, Enu{h, 0, z(h, 0)}, Enu{0, -h, z(0, -h)}, Enu{0, h, z(0, h)});
  const double len = std::sqrt(0.25 + 0.0625 + 1);
  EXPECT_NEAR(n[0], -0.5 / len, 1e-15);
  EXPECT_NEAR(n[1], 0.25 / len, 1e-15);
  EXPECT_NEAR(n[2], 1.0 / len, 1e-15);
}

TEST(BuildMesh, NormalOfParaboloidIsExact) {
  // z = a (x^2 + y^2): the true normal at (x, y) is (-2ax, -2ay, 1) normalised.
  const double a = 1e-3, h = 50;
  auto z = [&](double x, double y) { return a * (x * x + y * y); };
  for (double x : {-300.0, 0.0, 125.0})
    for (double y : {-50.0, 200.0}) {
      const auto n = vertexNormal(Enu{x - h, y, z(x - h, y)}, Enu{x + h, y, z(x + h, y)}, Enu{x, y - h, z(x, y - h)},
                                  Enu{x, y + h, z(x, y + h)});
      const double gx = -2 * a * x, gy = -2 * a * y, len = std::sqrt(gx * gx + gy * gy + 1);
      EXPECT_NEAR(n[0], gx / len, 1e-12);
      EXPECT_NEAR(n[1], gy / len, 1e-12);
      EXPECT_NEAR(n[2], 1 / len, 1e-12);
    }
}

TEST(BuildMesh, TopologyWindingAndTexcoords) {
  // A 3 x 2 vertex tile of a flat grid (geodetic positions given directly), on a lattice at the
  // frame's origin.
  GridPlan plan;
  plan.data = {0, 0, 2, 1};
  plan.frame = LocalFrame({42.5, 1.5, 0});
  plan.positionStepM = 1.0 / 128;
  VertexWindow w;
  w.range = {0, 0, 2, 1};
  for (int j = 0; j <= 1; ++j)
    for (int i = 0; i <= 2; ++i) {
      w.latDeg.push_back(42.5 + j * 0.0005);
      w.lonDeg.push_back(1.5 + i * 0.0005);
      w.heightM.push_back(1000.0);
      w.state.push_back(1);
    }
  const Ecef o = plan.frame.toEcef({0, 0, 0});
  const TileLattice lattice{{std::round(o.x), std::round(o.y), std::round(o.z)}, plan.positionStepM, plan.frame};
  const EcefGrid ecef = toEcefGrid(w, w.range);
  const TileGeometry g = buildMesh(w, ecef, {0, 0, 2, 1}, plan, lattice);
  ASSERT_EQ(g.positions.size(), 18u);
  ASSERT_EQ(g.indices.size(), 2u * 2 * 3);  // 2 cells, 2 triangles each
  auto enu = [&](std::uint32_t v) {
    return plan.frame.rotateFromEcef({g.positions[v * 3], g.positions[v * 3 + 1], g.positions[v * 3 + 2]});
  };
  for (std::size_t t = 0; t < g.indices.size(); t += 3) {
    const Enu a = enu(g.indices[t]), b = enu(g.indices[t + 1]), c = enu(g.indices[t + 2]);
    // Counter-clockwise seen from above: the face normal (b - a) x (c - a) points up.
    EXPECT_GT((b.e - a.e) * (c.n - a.n) - (b.n - a.n) * (c.e - a.e), 0.0) << "triangle " << t / 3 << " faces down";
  }
  for (std::size_t v = 0; v < 6; ++v) {
    // On the lattice, within half a step of the exact point along each axis.
    const double exact[3] = {ecef.points[v].x - lattice.origin.x, ecef.points[v].y - lattice.origin.y,
                             ecef.points[v].z - lattice.origin.z};
    for (int a = 0; a < 3; ++a) {
      EXPECT_EQ(std::fmod(static_cast<double>(g.positions[v * 3 + a]), lattice.stepM), 0.0);
      EXPECT_LE(std::abs(g.positions[v * 3 + a] - exact[a]), lattice.stepM / 2);
    }
    // Flat ground: the normal is the vertex's own up, in ECEF and in its ENU frame.
    const Enu up = LocalFrame({w.latDeg[v], w.lonDeg[v], 0}).rotateFromEcef({g.normals[v * 3], g.normals[v * 3 + 1], g.normals[v * 3 + 2]});
    EXPECT_NEAR(up.u, 1.0, 1e-6);
    EXPECT_NEAR(g.normalEnu[v * 3 + 2], 1.0, 1e-9);
  }
  EXPECT_FLOAT_EQ(g.texcoords[0], 0.5f / 3);  // vertex (0, 0): west column, bottom (south) row
  EXPECT_FLOAT_EQ(g.texcoords[1], 1.5f / 2);
  EXPECT_FLOAT_EQ(g.texcoords[5 * 2 + 0], 2.5f / 3);  // vertex (2, 1): east, top (north) row
  EXPECT_FLOAT_EQ(g.texcoords[5 * 2 + 1], 0.5f / 2);
}
