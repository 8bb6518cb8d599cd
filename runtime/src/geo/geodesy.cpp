// ENU <-> ECEF <-> WGS84, on GeographicLib's exact geocentric conversion.
#include <clearroute/geodesy.h>

#include <GeographicLib/Geocentric.hpp>

#include <cmath>
#include <numbers>

namespace clearroute {

Ecef geodeticToEcef(const Geodetic& g) {
  Ecef p;
  GeographicLib::Geocentric::WGS84().Forward(g.latDeg, g.lonDeg, g.heightM, p.x, p.y, p.z);
  return p;
}

Geodetic ecefToGeodetic(const Ecef& p) {
  Geodetic g;
  GeographicLib::Geocentric::WGS84().Reverse(p.x, p.y, p.z, g.latDeg, g.lonDeg, g.heightM);
  return g;
}

LocalFrame::LocalFrame(Geodetic origin) : origin_(origin), originEcef_(geodeticToEcef(origin)) {
  const double lat = origin.latDeg * std::numbers::pi / 180.0;
  const double lon = origin.lonDeg * std::numbers::pi / 180.0;
  const double sp = std::sin(lat), cp = std::cos(lat), sl = std::sin(lon), cl = std::cos(lon);
  axes_[0] = {-sl, cl, 0.0};                // east
  axes_[1] = {-sp * cl, -sp * sl, cp};      // north
  axes_[2] = {cp * cl, cp * sl, sp};        // up
}

Enu LocalFrame::fromEcef(const Ecef& p) const {
  const double d[3] = {p.x - originEcef_.x, p.y - originEcef_.y, p.z - originEcef_.z};
  Enu out;
  out.e = axes_[0][0] * d[0] + axes_[0][1] * d[1] + axes_[0][2] * d[2];
  out.n = axes_[1][0] * d[0] + axes_[1][1] * d[1] + axes_[1][2] * d[2];
  out.u = axes_[2][0] * d[0] + axes_[2][1] * d[1] + axes_[2][2] * d[2];
  return out;
}

Enu LocalFrame::rotateFromEcef(const Ecef& v) const {
  return {axes_[0][0] * v.x + axes_[0][1] * v.y + axes_[0][2] * v.z,
          axes_[1][0] * v.x + axes_[1][1] * v.y + axes_[1][2] * v.z,
          axes_[2][0] * v.x + axes_[2][1] * v.y + axes_[2][2] * v.z};
}

Ecef LocalFrame::rotateToEcef(const Enu& v) const {
  return {axes_[0][0] * v.e + axes_[1][0] * v.n + axes_[2][0] * v.u,
          axes_[0][1] * v.e + axes_[1][1] * v.n + axes_[2][1] * v.u,
          axes_[0][2] * v.e + axes_[1][2] * v.n + axes_[2][2] * v.u};
}

Ecef LocalFrame::toEcef(const Enu& p) const {
  Ecef out = originEcef_;
  out.x += axes_[0][0] * p.e + axes_[1][0] * p.n + axes_[2][0] * p.u;
  out.y += axes_[0][1] * p.e + axes_[1][1] * p.n + axes_[2][1] * p.u;
  out.z += axes_[0][2] * p.e + axes_[1][2] * p.n + axes_[2][2] * p.u;
  return out;
}

Enu LocalFrame::toEnu(const Geodetic& g) const { return fromEcef(geodeticToEcef(g)); }

Geodetic LocalFrame::toGeodetic(const Enu& p) const { return ecefToGeodetic(toEcef(p)); }

std::array<double, 16> LocalFrame::enuToEcefColumnMajor() const {
  // Columns: east, north, up axes in ECEF, then the origin.
  return {axes_[0][0], axes_[0][1], axes_[0][2], 0.0,  //
          axes_[1][0], axes_[1][1], axes_[1][2], 0.0,  //
          axes_[2][0], axes_[2][1], axes_[2][2], 0.0,  //
          originEcef_.x, originEcef_.y, originEcef_.z, 1.0};
}

ColumnMajor4 multiply(const ColumnMajor4& a, const ColumnMajor4& b) {
  ColumnMajor4 c{};
  for (int col = 0; col < 4; ++col)
    for (int row = 0; row < 4; ++row) {
      double sum = 0;
      for (int k = 0; k < 4; ++k) sum += a[k * 4 + row] * b[col * 4 + k];
      c[col * 4 + row] = sum;
    }
  return c;
}

ColumnMajor4 rigidInverse(const ColumnMajor4& m) {
  // [R t]^-1 = [R^T -R^T t].
  ColumnMajor4 inv{};
  for (int row = 0; row < 3; ++row) {
    for (int col = 0; col < 3; ++col) inv[col * 4 + row] = m[row * 4 + col];
    inv[12 + row] = -(m[row * 4] * m[12] + m[row * 4 + 1] * m[13] + m[row * 4 + 2] * m[14]);
  }
  inv[15] = 1;
  return inv;
}

std::array<double, 3> transformPoint(const ColumnMajor4& m, const std::array<double, 3>& p) {
  return {m[0] * p[0] + m[4] * p[1] + m[8] * p[2] + m[12], m[1] * p[0] + m[5] * p[1] + m[9] * p[2] + m[13],
          m[2] * p[0] + m[6] * p[1] + m[10] * p[2] + m[14]};
}

}  // namespace clearroute
