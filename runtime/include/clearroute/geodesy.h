// clearroute runtime: named coordinate frames and the conversions between them.
//
// Frames used across clearroute:
//   Geodetic  WGS84 latitude/longitude (degrees) and height above the ellipsoid (metres).
//   Ecef      WGS84 earth-centred, earth-fixed Cartesian (metres).
//   Enu       the tileset frame: a local east-north-up Cartesian frame (metres), tangent to the
//             ellipsoid at the tileset's origin. Tile positions are stored in it (as glTF y-up,
//             see tile.h) and the tileset's root transform maps it to ECEF.
// Heights: clearroute stores the DEM's heights unchanged as ellipsoidal heights (no geoid
// separation is applied, since no geoid model is available offline); the tileset's extras record
// the source's vertical datum.
#pragma once

#include <clearroute/core_export.h>

#include <array>

namespace clearroute {

struct Geodetic {
  double latDeg = 0;   ///< WGS84 latitude, degrees, north positive
  double lonDeg = 0;   ///< WGS84 longitude, degrees, east positive
  double heightM = 0;  ///< height above the WGS84 ellipsoid, metres
};

struct Ecef {
  double x = 0, y = 0, z = 0;  ///< metres
};

struct Enu {
  double e = 0, n = 0, u = 0;  ///< metres, east/north/up of the frame origin
};

/// A local east-north-up frame at a geodetic origin. Immutable after construction, so one
/// instance may be shared by many threads.
class CLEARROUTE_CORE_EXPORT LocalFrame {
 public:
  LocalFrame() : LocalFrame(Geodetic{}) {}
  explicit LocalFrame(Geodetic origin);

  [[nodiscard]] const Geodetic& origin() const { return origin_; }
  [[nodiscard]] Enu toEnu(const Geodetic& g) const;
  [[nodiscard]] Geodetic toGeodetic(const Enu& p) const;
  [[nodiscard]] Ecef toEcef(const Enu& p) const;
  [[nodiscard]] Enu fromEcef(const Ecef& p) const;
  /// A direction (no translation): ECEF axes to this frame's east, north, up, and back.
  [[nodiscard]] Enu rotateFromEcef(const Ecef& v) const;
  [[nodiscard]] Ecef rotateToEcef(const Enu& v) const;
  /// The 4x4 matrix taking ENU (metres) to ECEF (metres), column-major as in 3D Tiles.
  [[nodiscard]] std::array<double, 16> enuToEcefColumnMajor() const;

 private:
  Geodetic origin_;
  Ecef originEcef_;
  // Rows are the ECEF directions of east, north and up.
  std::array<std::array<double, 3>, 3> axes_{};
};

/// A 4x4 matrix, column-major as 3D Tiles and glTF store them: element (row r, column c) is
/// m[c * 4 + r].
using ColumnMajor4 = std::array<double, 16>;

/// a * b (apply b first). Pure.
CLEARROUTE_CORE_EXPORT ColumnMajor4 multiply(const ColumnMajor4& a, const ColumnMajor4& b);

/// The inverse of a rigid transform (a rotation and a translation). Pure.
CLEARROUTE_CORE_EXPORT ColumnMajor4 rigidInverse(const ColumnMajor4& m);

/// m * (x, y, z, 1), the first three components. Pure.
CLEARROUTE_CORE_EXPORT std::array<double, 3> transformPoint(const ColumnMajor4& m, const std::array<double, 3>& p);

/// WGS84 geodetic to ECEF and back (GeographicLib). Thread-safe.
CLEARROUTE_CORE_EXPORT Ecef geodeticToEcef(const Geodetic& g);
CLEARROUTE_CORE_EXPORT Geodetic ecefToGeodetic(const Ecef& p);

}  // namespace clearroute
