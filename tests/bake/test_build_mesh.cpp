// Mesh kernel: normals of analytic surfaces (central differences are exact for quadratics),
// grid topology and winding, texture coordinates on texel centres.
#include "build_mesh.h"

#include <gtest/gtest.h>

#include <cmath>

using namespace clearroute;
using namespace clearroute::bake;

TEST(BuildMesh, NormalOfPlaneIsExact) {
  auto z = [](double x, double y) { return 3.0 + 0.5 * x - 0.25 * y; };
  const double h = 50;
  const auto n = vertexNormal({-h, 0, z(-h, 0)}, {h, 0, z(h, 0)}, {0, -h, z(0, -h)}, {0, h, z(0, h)});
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
      const auto n = vertexNormal({x - h, y, z(x - h, y)}, {x + h, y, z(x + h, y)}, {x, y - h, z(x, y - h)},
                                  {x, y + h, z(x, y + h)});
      const double gx = -2 * a * x, gy = -2 * a * y, len = std::sqrt(gx * gx + gy * gy + 1);
      EXPECT_NEAR(n[0], gx / len, 1e-12);
      EXPECT_NEAR(n[1], gy / len, 1e-12);
      EXPECT_NEAR(n[2], 1 / len, 1e-12);
    }
}

TEST(BuildMesh, TopologyWindingAndTexcoords) {
  // A 3 x 2 vertex tile of a flat grid, with geodetic positions near the frame origin.
  GridPlan plan;
  plan.verticesX = 3;
  plan.verticesY = 2;
  plan.frame = LocalFrame({42.5, 1.5, 0});
  VertexWindow w;
  w.range = {0, 0, 2, 1};
  for (int j = 0; j <= 1; ++j)
    for (int i = 0; i <= 2; ++i) {
      w.latDeg.push_back(42.5 + j * 0.0005);
      w.lonDeg.push_back(1.5 + i * 0.0005);
      w.heightM.push_back(1000.0);
      w.state.push_back(1);
    }
  const TileGeometry g = buildMesh(w, toEnuGrid(w, w.range, plan), {0, 0, 2, 1}, plan);
  ASSERT_EQ(g.positionsGltf.size(), 18u);
  ASSERT_EQ(g.indices.size(), 2u * 2 * 3);  // 2 cells, 2 triangles each
  for (std::size_t t = 0; t < g.indices.size(); t += 3) {
    const float* a = &g.positionsGltf[g.indices[t] * 3];
    const float* b = &g.positionsGltf[g.indices[t + 1] * 3];
    const float* c = &g.positionsGltf[g.indices[t + 2] * 3];
    // glTF y-up: the face normal (b - a) x (c - a) must point up (+y).
    const double ux = b[0] - a[0], uz = b[2] - a[2], vx = c[0] - a[0], vz = c[2] - a[2];
    EXPECT_GT(uz * vx - ux * vz, 0.0) << "triangle " << t / 3 << " faces down";
  }
  for (std::size_t v = 0; v < 6; ++v) EXPECT_NEAR(g.normalsGltf[v * 3 + 1], 1.0, 1e-6);  // flat: up
  EXPECT_FLOAT_EQ(g.texcoords[0], 0.5f / 3);  // vertex (0, 0): west column, bottom (south) row
  EXPECT_FLOAT_EQ(g.texcoords[1], 1.5f / 2);
  EXPECT_FLOAT_EQ(g.texcoords[5 * 2 + 0], 2.5f / 3);  // vertex (2, 1): east, top (north) row
  EXPECT_FLOAT_EQ(g.texcoords[5 * 2 + 1], 0.5f / 2);
}
