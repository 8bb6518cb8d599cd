// The navigation camera (Takahashi et al. 2006, Sec. 3.1) and the shared camera helpers, against
// exact answers: the car at the lower centre, the tilt, the distance, and the matrix conventions.
#include <clearroute/camera.h>

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <numbers>

using namespace clearroute;

namespace {

constexpr double kPi = std::numbers::pi;

Route straightRoute(double headingRad, double lengthM, int segments) {
  Route r;
  for (int i = 0; i <= segments; ++i) {
    const double s = lengthM * i / segments;
    r.points.push_back({100 + s * std::cos(headingRad), -50 + s * std::sin(headingRad), 1200});
    r.distanceM.push_back(s);
  }
  r.lengthM = lengthM;
  return r;
}

/// The optical axis in world coordinates: minus the third row of the view rotation.
std::array<double, 3> axisOf(const CameraView& v) { return {-v.view[2], -v.view[6], -v.view[10]}; }

}  // namespace

TEST(Camera, CarAtLowerCentreForTiltsAndHeadings) {
  const std::vector<Enu> cars = {{0, 0, 0}, {12345.5, -6789.25, 2100}, {-40000, 35000, 2900}};
  for (const double tilt : {20.0, 30.0, 45.0, 60.0, 70.0})
    for (const double heading : {0.0, 0.7, kPi / 2, -2.5, kPi, 3 * kPi / 4})
      for (const Enu& car : cars) {
        NavCameraOptions o;
        o.tiltDeg = tilt;
        const auto cam = navigationCamera(o, car, heading);
        ASSERT_TRUE(cam.ok()) << cam.errors.joinedErrors();
        const ScreenPoint p = projectToScreen(*cam.value, car);
        ASSERT_TRUE(p.inFront);
        EXPECT_NEAR(p.x, 320.0, 1e-6) << "tilt " << tilt << " heading " << heading;
        EXPECT_NEAR(p.y, 0.8 * 480.0, 1e-6) << "tilt " << tilt << " heading " << heading;
        EXPECT_GT(p.depthNdc, -1.0);
        EXPECT_LT(p.depthNdc, 1.0);
      }
}

TEST(Camera, CarAtOtherFractionsFovsAndViewports) {
  for (const double fraction : {0.5, 0.65, 0.9})
    for (const double fovy : {30.0, 45.0, 60.0}) {
      NavCameraOptions o;
      o.carScreenFraction = fraction;
      o.fovyDeg = fovy;
      o.width = 1280;
      o.height = 720;
      const Enu car{500, 700, 1500};
      const auto cam = navigationCamera(o, car, 1.1);
      ASSERT_TRUE(cam.ok()) << cam.errors.joinedErrors();
      const ScreenPoint p = projectToScreen(*cam.value, car);
      EXPECT_NEAR(p.x, 640.0, 1e-6);
      EXPECT_NEAR(p.y, fraction * 720.0, 1e-6);
    }
}

TEST(Camera, ViewDirectionTiltedExactlyAndAlongHeading) {
  for (const double tilt : {20.0, 30.0, 52.5, 70.0})
    for (const double heading : {0.0, 1.0, -1.9, kPi}) {
      NavCameraOptions o;
      o.tiltDeg = tilt;
      const auto cam = navigationCamera(o, {10, 20, 300}, heading);
      ASSERT_TRUE(cam.ok());
      const auto d = axisOf(*cam.value);
      EXPECT_NEAR(std::hypot(std::hypot(d[0], d[1]), d[2]), 1.0, 1e-14);
      EXPECT_NEAR(std::atan2(-d[2], std::hypot(d[0], d[1])), tilt * kPi / 180, 1e-13);
      EXPECT_NEAR(std::remainder(std::atan2(d[1], d[0]) - heading, 2 * kPi), 0.0, 1e-13);
      // No roll: the screen's x axis (first row) is horizontal.
      EXPECT_NEAR(cam.value->view[8], 0.0, 1e-14);
    }
}

TEST(Camera, EyeExactlyAtDistanceBehindAndAboveTheCar) {
  for (const double dist : {250.0, 1000.0, 3000.0})
    for (const double heading : {0.0, 0.4, -2.0}) {
      NavCameraOptions o;
      o.distanceM = dist;
      const Enu car{1000, -2000, 1800};
      const auto cam = navigationCamera(o, car, heading);
      ASSERT_TRUE(cam.ok());
      const auto& e = cam.value->eye;
      const double de = e[0] - car.e, dn = e[1] - car.n, du = e[2] - car.u;
      EXPECT_NEAR(std::sqrt(de * de + dn * dn + du * du), dist, 1e-9 * dist);
      EXPECT_LT(de * std::cos(heading) + dn * std::sin(heading), 0.0);  // behind
      EXPECT_NEAR(-de * std::sin(heading) + dn * std::cos(heading), 0.0, 1e-9);  // not to the side
      EXPECT_GT(du, 0.0);  // above
      // The view matrix maps the eye to the origin.
      const auto& v = cam.value->view;
      for (std::size_t r = 0; r < 3; ++r)
        EXPECT_NEAR(v[r] * e[0] + v[4 + r] * e[1] + v[8 + r] * e[2] + v[12 + r], 0.0, 1e-9);
    }
}

TEST(Camera, HeadingConventionEastAndNorth) {
  NavCameraOptions o;
  const Enu car{0, 0, 0};
  const auto east = navigationCamera(o, car, 0);
  ASSERT_TRUE(east.ok());
  EXPECT_LT(east.value->eye[0], -100.0);  // heading east: the camera is west of the car
  EXPECT_NEAR(east.value->eye[1], 0.0, 1e-9);
  const auto north = navigationCamera(o, car, kPi / 2);
  ASSERT_TRUE(north.ok());
  EXPECT_NEAR(north.value->eye[0], 0.0, 1e-9);
  EXPECT_LT(north.value->eye[1], -100.0);  // heading north: the camera is south of the car
  // A point ahead of the car appears above it on screen; a point to its left, left of it.
  const ScreenPoint ahead = projectToScreen(*north.value, Enu{0, 500, 0});
  const ScreenPoint left = projectToScreen(*north.value, Enu{-100, 0, 0});
  EXPECT_LT(ahead.y, 384.0);
  EXPECT_NEAR(ahead.x, 320.0, 1e-9);
  EXPECT_LT(left.x, 320.0);
}

TEST(Camera, PerspectiveAndLookAtConventions) {
  CameraView v;
  v.width = 640;
  v.height = 480;
  v.view = lookAt(Enu{0, 0, 0}, Enu{0, 10, 0}, Enu{0, 0, 1});  // looking north, z up
  v.projection = perspective(90, 640.0 / 480.0, 10, 1000);
  // On the axis: the screen centre; on the near plane depth -1, on the far plane +1.
  const ScreenPoint nearP = projectToScreen(v, std::array<double, 3>{0, 10, 0});
  EXPECT_TRUE(nearP.inFront);
  EXPECT_NEAR(nearP.x, 320, 1e-12);
  EXPECT_NEAR(nearP.y, 240, 1e-12);
  EXPECT_NEAR(nearP.depthNdc, -1, 1e-12);
  EXPECT_NEAR(projectToScreen(v, std::array<double, 3>{0, 1000, 0}).depthNdc, 1, 1e-12);
  // fovy 90: a point 100 m ahead and 100 m up is on the top edge (y = 0); east is right.
  const ScreenPoint top = projectToScreen(v, std::array<double, 3>{0, 100, 100});
  EXPECT_NEAR(top.y, 0, 1e-9);
  EXPECT_NEAR(top.x, 320, 1e-9);
  const ScreenPoint right = projectToScreen(v, std::array<double, 3>{100 * 640.0 / 480.0, 100, 0});
  EXPECT_NEAR(right.x, 640, 1e-9);
  EXPECT_NEAR(right.y, 240, 1e-9);
  // Behind the camera; between the eye and the near plane.
  const ScreenPoint behind = projectToScreen(v, std::array<double, 3>{0, -10, 0});
  EXPECT_FALSE(behind.inFront);
  EXPECT_FALSE(behind.beyondNear);
  EXPECT_TRUE(std::isnan(behind.x));
  const ScreenPoint tooNear = projectToScreen(v, Enu{0, 5, 0});
  EXPECT_TRUE(tooNear.inFront);
  EXPECT_FALSE(tooNear.beyondNear);
  EXPECT_TRUE(nearP.beyondNear);
  // Degenerate input: eye == target gives the identity rotation translated to the eye; up along
  // the view direction falls back to north as up.
  const Mat4 id = lookAt(std::array<double, 3>{1, 2, 3}, {1, 2, 3}, {0, 0, 1});
  EXPECT_EQ(id[0], 1);
  EXPECT_EQ(id[5], 1);
  EXPECT_EQ(id[12], -1);
  EXPECT_EQ(id[14], -3);
  const Mat4 down = lookAt(Enu{0, 0, 100}, Enu{0, 0, 0}, Enu{0, 0, 1});
  EXPECT_NEAR(down[1], 0, 1e-15);  // screen up (second row) is north
  EXPECT_NEAR(down[5], 1, 1e-15);
  EXPECT_NEAR(down[10], 1, 1e-15);  // looking down: -z of the eye is world -z
  EXPECT_EQ(perspective(0, 1, 1, 2)[11], 0);
  EXPECT_EQ(perspective(45, 1, 2, 1)[15], 1);
}

TEST(Camera, InvalidOptionsGiveErrors) {
  const Enu car{0, 0, 0};
  auto fails = [&](NavCameraOptions o) { return !navigationCamera(o, car, 0).ok(); };
  NavCameraOptions o;
  EXPECT_FALSE(fails(o));
  o.tiltDeg = 20;
  EXPECT_FALSE(fails(o));
  o.tiltDeg = 70;
  EXPECT_FALSE(fails(o));
  for (const double bad : {19.9, 70.1, 0.0, 90.0, std::nan("")}) {
    o.tiltDeg = bad;
    const auto r = navigationCamera(o, car, 0);
    EXPECT_FALSE(r.ok()) << bad;
    EXPECT_TRUE(r.errors.hasErrors());
    EXPECT_NE(r.errors.joinedErrors().find("tiltDeg"), std::string::npos);
  }
  NavCameraOptions d;
  d.distanceM = 0;
  EXPECT_TRUE(fails(d));
  d.distanceM = 30000;  // beyond the far plane
  EXPECT_TRUE(fails(d));
  d.distanceM = 5;  // inside the near plane
  EXPECT_TRUE(fails(d));
  NavCameraOptions w;
  w.width = 0;
  EXPECT_TRUE(fails(w));
  NavCameraOptions f;
  f.fovyDeg = 180;
  EXPECT_TRUE(fails(f));
  NavCameraOptions c;
  c.carScreenFraction = 1.2;
  EXPECT_TRUE(fails(c));
  NavCameraOptions steep;  // tilt 70 + a car near the bottom of a wide view: the car ray passes vertical
  steep.tiltDeg = 70;
  steep.fovyDeg = 120;
  steep.carScreenFraction = 1.0;
  EXPECT_TRUE(fails(steep));
  NavCameraOptions planes;
  planes.nearM = 100;
  planes.farM = 50;
  EXPECT_TRUE(fails(planes));
  EXPECT_FALSE(navigationCamera(NavCameraOptions{}, Enu{std::nan(""), 0, 0}, 0).ok());
  EXPECT_FALSE(navigationCamera(NavCameraOptions{}, car, std::numeric_limits<double>::infinity()).ok());
}

TEST(Camera, OnRouteUsesPositionAndSmoothedHeading) {
  const double heading = 0.6;
  const Route r = straightRoute(heading, 2000, 20);
  const auto cam = navigationCameraOnRoute(NavCameraOptions{}, r, 750);
  ASSERT_TRUE(cam.ok()) << cam.errors.joinedErrors();
  const Enu car = pointAtDistance(r, 750);
  EXPECT_NEAR(car.e, 100 + 750 * std::cos(heading), 1e-9);
  const ScreenPoint p = projectToScreen(*cam.value, car);
  EXPECT_NEAR(p.x, 320, 1e-6);
  EXPECT_NEAR(p.y, 384, 1e-6);
  const auto d = axisOf(*cam.value);
  EXPECT_NEAR(std::atan2(d[1], d[0]), heading, 1e-12);
  EXPECT_FALSE(navigationCameraOnRoute(NavCameraOptions{}, Route{}, 0).ok());
}

// orthographic(): the glOrtho matrix. The box corners map to the NDC cube corners, w stays 1, and
// projectToScreen puts the box's left/top edge at pixel 0 and its centre at the viewport centre.
TEST(Camera, OrthographicMapsTheBoxToTheNdcCube) {
  const Mat4 p = orthographic(-200, 600, -100, 300, 10, 5010);
  auto apply = [&](double x, double y, double z) {
    std::array<double, 4> c{};
    for (int r = 0; r < 4; ++r) c[r] = p[0 * 4 + r] * x + p[1 * 4 + r] * y + p[2 * 4 + r] * z + p[3 * 4 + r];
    return c;
  };
  const auto lo = apply(-200, -100, -10);
  EXPECT_NEAR(lo[0], -1, 1e-12);
  EXPECT_NEAR(lo[1], -1, 1e-12);
  EXPECT_NEAR(lo[2], -1, 1e-12);
  EXPECT_DOUBLE_EQ(lo[3], 1);
  const auto hi = apply(600, 300, -5010);
  EXPECT_NEAR(hi[0], 1, 1e-12);
  EXPECT_NEAR(hi[1], 1, 1e-12);
  EXPECT_NEAR(hi[2], 1, 1e-12);
  EXPECT_DOUBLE_EQ(hi[3], 1);
  // Depth is linear in eye distance: halfway between near and far is NDC z 0.
  EXPECT_NEAR(apply(0, 0, -2510)[2], 0, 1e-12);

  CameraView cam;
  cam.width = 800;
  cam.height = 400;
  cam.view = lookAt(std::array<double, 3>{0, 0, 1000}, std::array<double, 3>{0, 0, 0}, std::array<double, 3>{0, 1, 0});
  cam.projection = orthographic(-400, 400, -200, 200, 1, 2000);
  const ScreenPoint centre = projectToScreen(cam, std::array<double, 3>{0, 0, 0});
  ASSERT_TRUE(centre.inFront);
  EXPECT_NEAR(centre.x, 400, 1e-9);
  EXPECT_NEAR(centre.y, 200, 1e-9);
  // Looking straight down with north up: a point 400 m west and 200 m north is the top-left corner.
  const ScreenPoint corner = projectToScreen(cam, std::array<double, 3>{-400, 200, 500});
  EXPECT_NEAR(corner.x, 0, 1e-9);
  EXPECT_NEAR(corner.y, 0, 1e-9);
  // Same pixel whatever the distance (no perspective division).
  const ScreenPoint far = projectToScreen(cam, std::array<double, 3>{-400, 200, -900});
  EXPECT_NEAR(far.x, 0, 1e-9);
  EXPECT_NEAR(far.y, 0, 1e-9);
}

TEST(Camera, OrthographicInvalidInputGivesIdentity) {
  Mat4 id{};
  id[0] = id[5] = id[10] = id[15] = 1;
  EXPECT_EQ(orthographic(1, 1, -1, 1, 0, 1), id);
  EXPECT_EQ(orthographic(-1, 1, 2, 1, 0, 1), id);
  EXPECT_EQ(orthographic(-1, 1, -1, 1, 5, 5), id);
  EXPECT_EQ(orthographic(-1, std::numeric_limits<double>::infinity(), -1, 1, 0, 1), id);
  // glOrtho allows a negative near distance.
  EXPECT_NE(orthographic(-1, 1, -1, 1, -10, 10), id);
}
