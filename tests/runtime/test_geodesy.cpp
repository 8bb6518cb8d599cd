// Frames: ENU <-> ECEF <-> WGS84 against values known exactly.
#include <clearroute/geodesy.h>

#include <gtest/gtest.h>

#include <cmath>

using namespace clearroute;

TEST(Geodesy, EcefOfEquatorAndPole) {
  const Ecef e = geodeticToEcef({0, 0, 0});
  EXPECT_NEAR(e.x, 6378137.0, 1e-6);  // WGS84 semi-major axis
  EXPECT_NEAR(e.y, 0.0, 1e-6);
  EXPECT_NEAR(e.z, 0.0, 1e-6);
  const Ecef p = geodeticToEcef({90, 0, 0});
  EXPECT_NEAR(p.z, 6356752.314245, 1e-5);  // semi-minor axis
}

TEST(Geodesy, EnuAxesAtOrigin) {
  const LocalFrame frame({42.5, 1.5, 0});
  const Enu o = frame.toEnu({42.5, 1.5, 0});
  EXPECT_NEAR(o.e, 0, 1e-7);
  EXPECT_NEAR(o.n, 0, 1e-7);
  EXPECT_NEAR(o.u, 0, 1e-7);
  const Enu up = frame.toEnu({42.5, 1.5, 100});
  EXPECT_NEAR(up.u, 100, 1e-7);
  EXPECT_NEAR(up.e, 0, 1e-7);
  // A point 0.01 degree north lies on the north axis (and slightly below the tangent plane).
  const Enu north = frame.toEnu({42.51, 1.5, 0});
  EXPECT_NEAR(north.e, 0, 1e-6);
  EXPECT_GT(north.n, 1100);
  EXPECT_LT(north.u, 0);
}

TEST(Geodesy, RoundTripsAndMatrixAgree) {
  const LocalFrame frame({42.5, 1.5, 0});
  const auto m = frame.enuToEcefColumnMajor();
  for (double lat : {42.0, 42.5, 43.0})
    for (double lon : {1.0, 1.7, 2.0}) {
      const Geodetic g{lat, lon, 2500.0};
      const Enu p = frame.toEnu(g);
      const Geodetic back = frame.toGeodetic(p);
      EXPECT_NEAR(back.latDeg, lat, 1e-10);
      EXPECT_NEAR(back.lonDeg, lon, 1e-10);
      EXPECT_NEAR(back.heightM, 2500.0, 1e-5);
      // The column-major matrix is the same map.
      const Ecef viaMatrix{m[0] * p.e + m[4] * p.n + m[8] * p.u + m[12], m[1] * p.e + m[5] * p.n + m[9] * p.u + m[13],
                           m[2] * p.e + m[6] * p.n + m[10] * p.u + m[14]};
      const Ecef direct = geodeticToEcef(g);
      EXPECT_NEAR(viaMatrix.x, direct.x, 1e-5);
      EXPECT_NEAR(viaMatrix.y, direct.y, 1e-5);
      EXPECT_NEAR(viaMatrix.z, direct.z, 1e-5);
    }
}
