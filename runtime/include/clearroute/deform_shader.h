// clearroute runtime: the occlusion-free deformation on the GPU. The reference GLSL ES 3.00
// shaders and the uniform values and texture that drive them, for any renderer (the GL renderer
// of gl_renderer.h, a head unit's own, a WebGL2 page).
//
// The vertex shader applies a frame's ViewDeformation (deform.h) to every vertex with the math of
// deformPoint (Takahashi et al. 2006, Sec. 6.1, Fig. 9, with deform.h's departures): the
// flattening phi of the original point s, bilinear from the sampled field (0 outside it, points
// with |phi| < 1e-4 left alone); p, the screen point of s; q, the screen point of s dropped to the
// car's horizontal plane; r = p + phi (q - p), unprojected at the eye depth of s. Normals and
// texture coordinates stay the original geometry's. The shader sources are the files of
// runtime/shaders/, embedded at build time (deform.glsl holds the uniforms and the function;
// terrain.vert / terrain.frag, line.vert / line.frag and car.vert / solid.frag the programs of the
// GL renderer). Design notes, precision and measurements: docs/design/gpu.md.
//
// Uniforms of deform.glsl (all highp; "ENU" is the tileset ENU frame, metres, z up; "eye" is the
// OpenGL eye frame, metres, looking down -z). Camera-relative, because highp is 32-bit float and
// ENU positions reach ~10 km, where a float's step is 1 mm:
//   vec3  uEyeHigh, uEyeLow  the eye position, ENU metres (-R^T t of the view matrix [R | t], so
//                            CameraView::eye is not read), as a float and the float of its
//                            remainder: s - eye = (s - uEyeHigh) - uEyeLow
//   mat3  uViewRotation      the view matrix's rotation, world to eye
//   vec3  uViewOffset        view * eye: the eye's eye-space position (0 for a view from lookAt)
//   mat4  uProjection        eye to clip (OpenGL, NDC z in [-1, 1]); its last row must be
//                            (0, 0, m32, m33) (perspective or orthographic), else no field is applied
//   sampler2D uFlattening    the field texture (below)
//   ivec2 uFieldSize         (nx, ny), samples along east and north; (0, 0): no field (the identity)
//   vec2  uFieldOrigin       (x0 - eye east, y0 - eye north): the first sample, metres, eye-relative
//   float uFieldStep         sample spacing, metres (> 0)
//   float uPlaneHeight       the car's plane (ViewDeformation::planeHeightM) minus the eye's up, metres
// Texture layout of uFlattening: R32F (GL_R32F, GL_RED, GL_FLOAT), nx wide, ny high, one mip level,
// NEAREST filtering (R32F is not filterable in ES 3.0; the shader reads it with texelFetch and
// computes the bilinear weights itself). Texel (i, j), texelFetch(uFlattening, ivec2(i, j), 0), is
// SampledField::v[j * nx + i], phi at ENU (x0 + i * step, y0 + j * step): columns go east, rows go
// north, row 0 the southernmost. v is uploaded as it is (glTexImage2D's first row is row 0).
//
// Thread-safety: pure functions and constant strings; safe to call concurrently.
// Errors: packDeformation returns them (never throws) for bad data; see there.
#pragma once

#include <clearroute/deform_shader_export.h>
#include <clearroute/projection.h>
#include <clearroute/deform.h>
#include <clearroute/result.h>

#include <array>
#include <span>
#include <string>
#include <string_view>

namespace clearroute {

/// A GLSL ES 3.00 program: complete vertex and fragment shader sources (each starts with
/// "#version 300 es").
struct GlslProgram {
  std::string vertex;
  std::string fragment;
};

/// deform.glsl as it is: the deformation's uniforms and functions (clearrouteDeformedEye(s): the
/// eye-space point, metres, at which the original ENU point s is drawn), without a #version line,
/// for a renderer that writes its own main.
CLEARROUTE_DEFORM_SHADER_EXPORT std::string_view deformShaderLibrary();

/// The terrain program (terrain.vert + terrain.frag). Vertex inputs: aPosition (vec3, ENU metres,
/// original), aNormal (vec3, unit, ENU), aTexcoord (vec2, glTF convention, v down). Uniforms
/// besides deform.glsl's: uSun (vec3, unit, ENU, towards the sun), uAmbient (float, [0, 1]),
/// uShaded (bool: Lambert on; false: shade 1), uTexture (usampler2D, RGB8UI, row 0 the image's top),
/// uTextureSize (ivec2, texels), uTextured (bool), uBaseColor (uvec3, 0..255, untextured meshes).
/// Outputs: location 0 RGBA8UI colour, location 1 R32UI the window depth's float bits.
CLEARROUTE_DEFORM_SHADER_EXPORT GlslProgram terrainProgram();

/// The line program (line.vert + line.frag): one instance per segment, 4 vertices (a triangle
/// strip). Instance inputs: aStart, aEnd (vec3, ENU metres), aColor (uvec4, 0..255), aStyle (vec4:
/// width px, depth bias m, depth tested 0 / 1, through the field 0 / 1). Uniforms besides
/// deform.glsl's: uViewport (vec2, pixels), uAffineProjection (bool), uDepthBits (usampler2D, the
/// terrain pass's R32UI depth). Output: location 0 RGBA8UI colour.
CLEARROUTE_DEFORM_SHADER_EXPORT GlslProgram lineProgram();

/// The car program (car.vert + solid.frag): aOffset (vec2, corner minus centroid, ENU metres),
/// uCar (vec3, the car's original ENU position), uColor (uvec4, 0..255). Output: RGBA8UI colour.
CLEARROUTE_DEFORM_SHADER_EXPORT GlslProgram carProgram();

/// Largest field side, samples: GL_MAX_TEXTURE_SIZE is at least 2048 in every ES 3.0 driver.
inline constexpr int kMaxFieldSamples = 2048;

/// Everything the shaders need for one frame, as uploaded (floats). Plain value; `texels` views
/// the ViewDeformation's samples (or a constant zero texel), so it is valid while that lives.
struct DeformShaderValues {
  std::array<float, 3> eyeHigh{}, eyeLow{};
  std::array<float, 9> viewRotation{};  ///< mat3, column-major
  std::array<float, 3> viewOffset{};
  std::array<float, 16> projection{};  ///< mat4, column-major
  std::array<int, 2> fieldSize{};      ///< (nx, ny); (0, 0): no field
  std::array<float, 2> fieldOrigin{};
  float fieldStep = 1;
  float planeHeight = 0;
  int textureWidth = 1, textureHeight = 1;  ///< the R32F texture's size (1 x 1 when there is no field)
  std::span<const float> texels;            ///< textureWidth * textureHeight values, row 0 first
  std::array<float, 2> viewport{};          ///< uViewport: width, height, pixels
  bool affineProjection = false;            ///< uAffineProjection: orthographic (bottom row 0 0 0 1)
  /// The least and greatest phi the shader can see (0 included: phi is 0 outside the samples).
  /// Within [0, 1] every drawn point lies on the screen between its p and its q, so a renderer may
  /// cull geometry whose original box and its drop to the car's plane are both off screen.
  std::array<float, 2> flatteningRange{};
};

/// Packs a frame for the shaders. Pure: no GL calls, no allocation. `deformation` null: the
/// perspective view (no field). A field with nx or ny below 2 is no field (sampleAt gives 0
/// everywhere), and so is a camera whose projection cannot be unprojected at a depth (the CPU's
/// deformPoint then leaves every point too). Errors: a non-finite view or projection, a viewport outside
/// 1 .. kMaxViewportPx (render.h); a deformation whose camera is not `camera` (view, projection
/// and viewport must be equal: the field is applied in the frame's own view); a field whose values
/// do not number nx * ny, with a non-finite value, origin or step, a step <= 0, or a side above
/// kMaxFieldSamples.
CLEARROUTE_DEFORM_SHADER_EXPORT Result<DeformShaderValues> packDeformation(const CameraView& camera, const ViewDeformation* deformation);

}  // namespace clearroute
