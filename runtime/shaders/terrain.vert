// clearroute terrain: the reference vertex shader. The terrain vertex is drawn where the field
// moves it (deform.glsl); its texture coordinate and its Lambert shade come from the original
// geometry (deform.h), as in the CPU reference renderer (render.h, ShadingOptions):
// shade = ambient + (1 - ambient) max(0, n . sun), per vertex, interpolated perspective-correctly.

in highp vec3 aPosition;  // ENU metres, original
in highp vec3 aNormal;    // unit, ENU, original
in highp vec2 aTexcoord;  // glTF convention: u right, v down the image

uniform highp vec3 uSun;       // unit, ENU, towards the sun
uniform highp float uAmbient;  // in [0, 1]
uniform bool uShaded;          // false: shade 1 (no normals, or ambient 1)

out highp vec2 vTexcoord;
out highp float vShade;

void main() {
  gl_Position = uProjection * vec4(clearrouteDeformedEye(aPosition), 1.0);
  vTexcoord = aTexcoord;
  vShade = uShaded ? uAmbient + (1.0 - uAmbient) * max(0.0, dot(aNormal, uSun)) : 1.0;
}
