// clearroute car: the green wedge (drawCar in render.h), a flat triangle in the horizontal plane
// around the car, drawn on top of everything. Its centroid goes through the field (deform.glsl),
// its corners keep their horizontal offsets from it, as the CPU renderer draws the wedge around
// the deformed car.

in highp vec2 aOffset;        // corner - centroid, ENU metres (east, north)
uniform highp vec3 uCar;      // the car's original position, ENU metres

void main() {
  highp vec3 centre = clearrouteDeformedEye(uCar);
  gl_Position = uProjection * vec4(centre + uViewRotation * vec3(aOffset, 0.0), 1.0);
}
