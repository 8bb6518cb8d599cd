// clearroute: the occlusion-free terrain deformation as a GLSL ES 3.00 vertex-shader function.
//
// Takahashi et al. 2006, Sec. 6.1 and Fig. 9, as clearroute applies it (deformPoint in
// runtime/include/clearroute/deform.h): the original point s is drawn at its perspective screen
// point p moved towards q, its screen point dropped to the car's horizontal plane, by the
// flattening phi(s): r = p + phi (q - p), unprojected at the eye depth of s. This file holds the
// uniforms and the function only (no #version, no main); the library prepends the version line
// and appends a stage's main (terrain.vert, line.vert, car.vert). Every uniform, its units and
// frame, and the texture layout are documented in runtime/include/clearroute/deform_shader.h,
// whose packDeformation fills them from a ViewDeformation.
//
// Precision: GLSL ES highp is 32-bit float, and ENU positions reach ~10 km, where a float's step
// is 1 mm. Everything below is camera-relative: s - eye is taken against the eye split into a
// float and its float remainder, so the rotation and the projection only see differences of
// kilometres, and the field's origin and the car's plane come relative to the eye too.

uniform highp vec3 uEyeHigh;        // eye, ENU metres, rounded to float
uniform highp vec3 uEyeLow;         // eye - uEyeHigh, metres
uniform highp mat3 uViewRotation;   // world-to-eye rotation (the view matrix's upper 3 x 3)
uniform highp vec3 uViewOffset;     // view * eye (the eye's own eye-space position; 0 for lookAt)
uniform highp mat4 uProjection;     // eye to clip (OpenGL, column-major)
uniform highp sampler2D uFlattening;  // R32F, texel (i, j) = phi at ENU (x0 + i step, y0 + j step)
uniform highp ivec2 uFieldSize;     // (nx, ny); below 2 in either: no field, the identity
uniform highp vec2 uFieldOrigin;    // (x0, y0) - eye (east, north), metres
uniform highp float uFieldStep;     // sample spacing, metres
uniform highp float uPlaneHeight;   // the car's plane, ENU up minus the eye's, metres

// kNegligiblePhi of runtime/src/deform/deform.cpp: below it a point is left where it is.
const highp float kClearrouteNegligiblePhi = 1e-4;

// s - eye, ENU metres.
highp vec3 clearrouteRelative(highp vec3 s) { return (s - uEyeHigh) - uEyeLow; }

// The flattening at a camera-relative horizontal position: bilinear between the four samples
// around it, 0 outside the samples (sampleAt in deform.h). R32F is not filterable in ES 3.0, so
// the weights are computed here, exactly as sampleAt does.
highp float clearrouteFlattening(highp vec2 relative) {
  if (uFieldSize.x < 2 || uFieldSize.y < 2) return 0.0;
  highp vec2 g = (relative - uFieldOrigin) / uFieldStep;
  if (!(g.x >= 0.0 && g.y >= 0.0 && g.x <= float(uFieldSize.x - 1) && g.y <= float(uFieldSize.y - 1))) return 0.0;
  highp ivec2 ij = min(ivec2(g), uFieldSize - 2);
  highp vec2 f = g - vec2(ij);
  highp float a0 = texelFetch(uFlattening, ij, 0).r;
  highp float a1 = texelFetch(uFlattening, ij + ivec2(1, 0), 0).r;
  highp float b0 = texelFetch(uFlattening, ij + ivec2(0, 1), 0).r;
  highp float b1 = texelFetch(uFlattening, ij + ivec2(1, 1), 0).r;
  highp float lo = a0 + f.x * (a1 - a0);
  highp float hi = b0 + f.x * (b1 - b0);
  return lo + f.y * (hi - lo);
}

// The eye-space position (metres) at which the original point s (ENU metres) is drawn. Points
// where phi is negligible, behind the eye, or whose p or q is not in front are not moved.
highp vec3 clearrouteDeformedEye(highp vec3 s) {
  highp vec3 relative = clearrouteRelative(s);
  highp vec3 eye = uViewRotation * relative + uViewOffset;
  highp float phi = clearrouteFlattening(relative.xy);
  if (abs(phi) < kClearrouteNegligiblePhi) return eye;
  highp float ze = eye.z;  // the eye depth is -ze
  if (!(ze < 0.0)) return eye;
  highp vec3 qEye = uViewRotation * vec3(relative.xy, uPlaneHeight) + uViewOffset;
  highp vec4 p = uProjection * vec4(eye, 1.0);
  highp vec4 q = uProjection * vec4(qEye, 1.0);
  if (!(p.w > 0.0) || !(q.w > 0.0)) return eye;
  // r in NDC (the screen is affine in NDC, so this is r = p + phi (q - p) in pixels).
  highp vec2 pn = p.xy / p.w;
  highp vec2 r = pn + phi * (q.xy / q.w - pn);
  // Unprojection at eye z = ze (unprojectAtEyeDepth): the projection's last row is (0, 0, m32, m33)
  // (packDeformation turns the field off otherwise), so clip w is known there and x, y solve a
  // 2 x 2 system.
  highp mat4 m = uProjection;
  highp float w = m[2][3] * ze + m[3][3];
  highp float bx = r.x * w - m[2][0] * ze - m[3][0];
  highp float by = r.y * w - m[2][1] * ze - m[3][1];
  highp float det = m[0][0] * m[1][1] - m[1][0] * m[0][1];
  return vec3((bx * m[1][1] - m[1][0] * by) / det, (m[0][0] * by - bx * m[0][1]) / det, ze);
}
