// clearroute lines: a pixel is painted when its centre lies within the radius of the segment
// (so ends and joins are round), and, for depth-tested lines, when the segment's 3D point at the
// centre line's nearest point (found perspective-correctly), moved the depth bias towards the
// eye, is not behind the terrain depth there, interpolated bilinearly between pixel centres
// (terrainDepthAt in render.h): the CPU reference renderer's rule and the visibility metric's. The
// bias grows with the terrain's depth change per pixel there (drapedDepthBiasM, render.h).

precision highp float;
precision highp int;
precision highp usampler2D;

uniform highp mat4 uProjection;
uniform highp vec2 uViewport;
uniform bool uAffineProjection;  // orthographic: lines of sight parallel to the eye's -z
uniform usampler2D uDepthBits;   // R32UI, the terrain's window depth as float bits, row 0 at the bottom

flat in highp vec4 vEnds;
flat in highp vec2 vInvW;
flat in highp vec3 vEyeA;
flat in highp vec3 vEyeB;
flat in highp uvec4 vColor;
flat in highp vec3 vStyle;

layout(location = 0) out highp uvec4 oColor;

highp float depthAt(int x, int y) {
  return uintBitsToFloat(texelFetch(uDepthBits, ivec2(x, int(uViewport.y) - 1 - y), 0).r);
}

// terrainDepthAt (render.h): screen pixels, y down; 1 outside the viewport.
highp float terrainDepthAt(highp vec2 p) {
  if (!(p.x >= 0.0 && p.y >= 0.0 && p.x < uViewport.x && p.y < uViewport.y)) return 1.0;
  highp float fx = clamp(p.x - 0.5, 0.0, uViewport.x - 1.0), fy = clamp(p.y - 0.5, 0.0, uViewport.y - 1.0);
  int x0 = int(fx), y0 = int(fy);
  int x1 = min(x0 + 1, int(uViewport.x) - 1), y1 = min(y0 + 1, int(uViewport.y) - 1);
  highp float ax = fx - float(x0), ay = fy - float(y0);
  highp float top = depthAt(x0, y0) + ax * (depthAt(x1, y0) - depthAt(x0, y0));
  highp float bottom = depthAt(x0, y1) + ax * (depthAt(x1, y1) - depthAt(x0, y1));
  return top + ay * (bottom - top);
}

// Eye depth (metres) of a window depth value; negative for an empty pixel (depth 1).
highp float eyeDepthOf(highp float d01) {
  if (!(d01 < 1.0)) return -1.0;
  highp float ndc = 2.0 * d01 - 1.0;
  highp float den = ndc * uProjection[2][3] - uProjection[2][2];
  return abs(den) > 0.0 ? -(uProjection[3][2] - ndc * uProjection[3][3]) / den : -1.0;
}

// terrainDepthSlopeM (render.h): at the pixel holding p, per axis the smaller one-sided eye-depth
// difference to a neighbour with terrain, the larger of the two axes; 0 without terrain.
highp float terrainDepthSlopeM(highp vec2 p) {
  if (!(p.x >= 0.0 && p.y >= 0.0 && p.x < uViewport.x && p.y < uViewport.y)) return 0.0;
  int px = int(p.x), py = int(p.y), w = int(uViewport.x), h = int(uViewport.y);
  highp float centre = eyeDepthOf(depthAt(px, py));
  if (centre < 0.0) return 0.0;
  highp float slope = 0.0;
  for (int axis = 0; axis < 2; ++axis) {
    highp float best = -1.0;
    for (int sgn = -1; sgn <= 1; sgn += 2) {
      int x = px + (axis == 0 ? sgn : 0), y = py + (axis == 1 ? sgn : 0);
      if (x < 0 || y < 0 || x >= w || y >= h) continue;
      highp float z = eyeDepthOf(depthAt(x, y));
      if (z >= 0.0) best = best < 0.0 ? abs(z - centre) : min(best, abs(z - centre));
    }
    slope = max(slope, max(best, 0.0));
  }
  return slope;
}

void main() {
  highp vec2 c = vec2(gl_FragCoord.x, uViewport.y - gl_FragCoord.y);
  highp vec2 a = vEnds.xy, d = vEnds.zw - vEnds.xy;
  highp float len2 = dot(d, d);
  highp float t = clamp(len2 > 0.0 ? dot(c - a, d) / len2 : 0.0, 0.0, 1.0);
  highp vec2 e = a + t * d - c;
  if (dot(e, e) > vStyle.x * vStyle.x) discard;
  if (vStyle.z > 0.5) {
    highp float iw = vInvW.x + t * (vInvW.y - vInvW.x);
    highp float s = iw > 0.0 ? t * vInvW.y / iw : t;
    highp vec3 eye = mix(vEyeA, vEyeB, s);
    // The bias: metres plus (vStyle.z - 1) pixels of the terrain's depth change (drapedDepthBiasM).
    highp float bias = vStyle.y + (vStyle.z - 1.0) * terrainDepthSlopeM(a + t * d);
    // pullTowardsEye (render_internal.h)
    if (uAffineProjection) {
      eye.z += bias;
    } else {
      highp float dist = length(eye);
      eye *= dist > bias ? 1.0 - bias / dist : 0.0;
    }
    highp vec4 clip = uProjection * vec4(eye, 1.0);
    highp float depth = clip.w > 0.0 && clip.z >= -clip.w ? 0.5 * clip.z / clip.w + 0.5 : 0.0;
    if (!(depth <= terrainDepthAt(a + t * d))) discard;
  }
  oColor = vColor;
}
