// The car's wedge (car_wedge.h).
#include <clearroute/car_wedge.h>

#include <cmath>

namespace clearroute {

std::array<Enu, 3> carWedgeCorners(const Enu& position, double headingRad) {
  // Forward and right in the horizontal plane (heading from east towards north).
  const double fe = std::cos(headingRad), fn = std::sin(headingRad);
  const double re = fn, rn = -fe;
  const double tip = kCarLengthM * 2 / 3, back = kCarLengthM / 3, half = kCarWidthM / 2;
  return {Enu{position.e + fe * tip, position.n + fn * tip, position.u},
          Enu{position.e - fe * back + re * half, position.n - fn * back + rn * half, position.u},
          Enu{position.e - fe * back - re * half, position.n - fn * back - rn * half, position.u}};
}

}  // namespace clearroute
