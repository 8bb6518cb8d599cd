// clearroute lines: a pixel is painted when its centre lies within the radius of the segment
// (so ends and joins are round), and, for depth-tested lines, when the segment's 3D point at the
// centre line's nearest point (found perspective-correctly), moved the depth bias towards the
// eye, is not behind the terrain depth there, interpolated bilinearly between pixel centres
// (terrainDepthAt in render.h): the CPU reference renderer's rule and the visibility metric's.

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
    // pullTowardsEye (render_internal.h)
    if (uAffineProjection) {
      eye.z += vStyle.y;
    } else {
      highp float dist = length(eye);
      eye *= dist > vStyle.y ? 1.0 - vStyle.y / dist : 0.0;
    }
    highp vec4 clip = uProjection * vec4(eye, 1.0);
    highp float depth = clip.w > 0.0 && clip.z >= -clip.w ? 0.5 * clip.z / clip.w + 0.5 : 0.0;
    if (!(depth <= terrainDepthAt(a + t * d))) discard;
  }
  oColor = vColor;
}
