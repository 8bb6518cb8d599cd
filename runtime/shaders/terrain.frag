// clearroute terrain: texture times shade, in the CPU reference renderer's integer arithmetic
// (runtime/src/render/render.cpp): a bilinear texture sample, clamped to the edge, with 8-bit
// sub-texel weights (texel centres at (i + 0.5) / size), times the shade in 1/256 steps; so the
// two renderers give the same bytes up to the interpolation of the texture coordinate and shade.
// The second output is the fragment's depth as bits, the depth buffer the library reads back
// (a depth buffer cannot be read with glReadPixels in ES 3.0).

precision highp float;
precision highp int;
precision highp usampler2D;

uniform usampler2D uTexture;   // RGB8UI, row 0 the image's top row
uniform highp ivec2 uTextureSize;
uniform bool uTextured;        // false: uBaseColor times the shade
uniform highp uvec3 uBaseColor;

in highp vec2 vTexcoord;
in highp float vShade;

layout(location = 0) out highp uvec4 oColor;      // RGBA8UI
layout(location = 1) out highp uint oDepthBits;  // R32UI: floatBitsToUint(window depth in [0, 1])

void main() {
  oDepthBits = floatBitsToUint(gl_FragCoord.z);
  highp uvec3 rgb;
  if (uTextured) {
    highp float maxX = float(uTextureSize.x - 1), maxY = float(uTextureSize.y - 1);
    highp float tx = vTexcoord.x * float(uTextureSize.x) - 0.5;
    highp float ty = vTexcoord.y * float(uTextureSize.y) - 0.5;
    tx = tx > 0.0 ? (tx < maxX ? tx : maxX) : 0.0;
    ty = ty > 0.0 ? (ty < maxY ? ty : maxY) : 0.0;
    highp int ix = int(tx * 256.0), iy = int(ty * 256.0);
    highp int x0 = ix >> 8, y0 = iy >> 8;
    highp uint fx = uint(ix & 255), fy = uint(iy & 255);
    highp int x1 = x0 + 1 < uTextureSize.x ? x0 + 1 : x0;
    highp int y1 = y0 + 1 < uTextureSize.y ? y0 + 1 : y0;
    highp uvec3 p00 = texelFetch(uTexture, ivec2(x0, y0), 0).rgb;
    highp uvec3 p10 = texelFetch(uTexture, ivec2(x1, y0), 0).rgb;
    highp uvec3 p01 = texelFetch(uTexture, ivec2(x0, y1), 0).rgb;
    highp uvec3 p11 = texelFetch(uTexture, ivec2(x1, y1), 0).rgb;
    highp uvec3 t = p00 * ((256u - fx) * (256u - fy)) + p10 * (fx * (256u - fy)) + p01 * ((256u - fx) * fy) +
                    p11 * (fx * fy);  // texel value times 65536
    highp float s256 = vShade * 256.0 + 0.5;
    highp uint shade = s256 > 0.0 ? (s256 < 1024.0 ? uint(s256) : 1024u) : 0u;
    // (t * shade + 2^23) >> 24 without overflowing 32 bits: with t = 256 a + b and
    // b * shade + 2^23 = 256 c + d, it is (a * shade + c) >> 16.
    highp uvec3 a = (t >> 8u) * shade;
    highp uvec3 c = ((t & 255u) * shade + 8388608u) >> 8u;
    rgb = min((a + c) >> 16u, uvec3(255u));
  } else {
    highp vec3 v = vec3(uBaseColor) * vShade + 0.5;
    rgb = uvec3(clamp(v, 0.0, 255.0));
  }
  oColor = uvec4(rgb, 255u);
}
