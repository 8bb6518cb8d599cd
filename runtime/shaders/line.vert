// clearroute lines (roads, the route, past positions): one instance per segment, drawn as a
// screen-space rectangle around it; line.frag keeps the pixels the CPU reference renderer paints
// (runtime/src/render/render_lines.cpp, RenderLine in render.h). The segment's ends go through the field
// (deform.glsl) when aStyle.w is 1 (points on the original terrain), and are taken as given when
// it is 0 (points the caller already placed, e.g. a route deformed with deformDraped).
// Screen coordinates in the varyings are the CPU renderer's: pixels, x right, y DOWN.

in highp vec3 aStart;      // ENU metres
in highp vec3 aEnd;        // ENU metres
in highp uvec4 aColor;     // RGB 0..255
in highp vec4 aStyle;      // width px, depth bias m, depth tested (0, or 1 + slope bias px), through the field (0 / 1)

uniform highp vec2 uViewport;  // width, height, pixels

flat out highp vec4 vEnds;   // screen (x, y) of both ends after near-plane clipping
flat out highp vec2 vInvW;   // 1 / clip w of both ends
flat out highp vec3 vEyeA;   // eye-space ends, metres
flat out highp vec3 vEyeB;
flat out highp uvec4 vColor;
flat out highp vec3 vStyle;  // radius px, depth bias m, depth tested (0, or 1 + slope bias px)

highp vec3 placedEye(highp vec3 s) {
  return aStyle.w > 0.5 ? clearrouteDeformedEye(s) : uViewRotation * clearrouteRelative(s) + uViewOffset;
}

void main() {
  highp vec3 ea = placedEye(aStart), eb = placedEye(aEnd);
  highp vec4 ca = uProjection * vec4(ea, 1.0), cb = uProjection * vec4(eb, 1.0);
  highp float da = ca.z + ca.w, db = cb.z + cb.w;  // >= 0: in front of the near plane
  vColor = aColor;
  vStyle = vec3(0.5 * aStyle.x, aStyle.y, aStyle.z);
  if (!(da >= 0.0) && !(db >= 0.0)) {
    gl_Position = vec4(2.0, 2.0, 0.0, 1.0);  // wholly behind the near plane: nothing drawn
    vEnds = vec4(0.0);
    vInvW = vec2(0.0);
    vEyeA = vec3(0.0);
    vEyeB = vec3(0.0);
    return;
  }
  // Cut from the inside end towards the outside one, in eye space (linear in clip space).
  if (!(db >= 0.0)) eb = mix(ea, eb, da / (da - db));
  if (!(da >= 0.0)) ea = mix(eb, ea, db / (db - da));
  ca = uProjection * vec4(ea, 1.0);
  cb = uProjection * vec4(eb, 1.0);
  highp vec2 a = vec2((ca.x / ca.w + 1.0) * 0.5 * uViewport.x, (1.0 - ca.y / ca.w) * 0.5 * uViewport.y);
  highp vec2 b = vec2((cb.x / cb.w + 1.0) * 0.5 * uViewport.x, (1.0 - cb.y / cb.w) * 0.5 * uViewport.y);
  vEnds = vec4(a, b);
  vInvW = vec2(1.0 / ca.w, 1.0 / cb.w);
  vEyeA = ea;
  vEyeB = eb;
  // The rectangle: the segment lengthened by the radius at both ends and widened by it, plus a
  // pixel so that every pixel centre within the radius is inside.
  highp float reach = vStyle.x + 1.0;
  highp vec2 d = b - a;
  highp float len = length(d);
  highp vec2 u = len > 0.0 ? d / len : vec2(1.0, 0.0);
  highp vec2 n = vec2(-u.y, u.x);
  int corner = gl_VertexID;
  highp vec2 along = corner < 2 ? a - reach * u : b + reach * u;
  highp vec2 screen = along + ((corner & 1) == 0 ? -reach : reach) * n;
  gl_Position = vec4(2.0 * screen.x / uViewport.x - 1.0, 1.0 - 2.0 * screen.y / uViewport.y, 0.0, 1.0);
}
