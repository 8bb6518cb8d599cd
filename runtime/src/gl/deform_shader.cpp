// The reference shaders and their uniform values (deform_shader.h; Takahashi et al. 2006, Sec. 6.1).
#include <clearroute/deform_shader.h>
#include <clearroute/render.h>

#include "shader_files.h"

#include <algorithm>
#include <cmath>

namespace clearroute {
namespace {

// "#line 1 N" numbers the parts in compile logs: 1 is deform.glsl, 2 the stage's own file.
std::string vertexStage(const char* stage) {
  return std::string("#version 300 es\n#line 1 1\n") + detail::kDeformGlsl + "#line 1 2\n" + stage;
}

std::string fragmentStage(const char* stage) {
  return std::string("#version 300 es\n#line 1 2\n") + stage;
}

bool finiteMatrix(const Mat4& m) {
  for (const double v : m)
    if (!std::isfinite(v)) return false;
  return true;
}

// The projection's last row is (0, 0, m32, m33) and its upper-left 2 x 2 is invertible: what
// unprojectAtEyeDepth (deform.h) needs; for any other the CPU leaves every point where it is.
bool unprojectable(const Mat4& m) {
  return m[3] == 0 && m[7] == 0 && std::abs(m[0] * m[5] - m[4] * m[1]) > 0;
}

bool sameCamera(const CameraView& a, const CameraView& b) {
  return a.view == b.view && a.projection == b.projection && a.width == b.width && a.height == b.height;
}

constexpr float kZeroTexel[1] = {0.0f};

}  // namespace

std::string_view deformShaderLibrary() {
  return detail::kDeformGlsl;
}

GlslProgram terrainProgram() {
  return {vertexStage(detail::kTerrainVert), fragmentStage(detail::kTerrainFrag)};
}

GlslProgram lineProgram() {
  return {vertexStage(detail::kLineVert), fragmentStage(detail::kLineFrag)};
}

GlslProgram carProgram() {
  return {vertexStage(detail::kCarVert), fragmentStage(detail::kSolidFrag)};
}

Result<DeformShaderValues> packDeformation(const CameraView& camera, const ViewDeformation* deformation) {
  if (!finiteMatrix(camera.view) || !finiteMatrix(camera.projection))
    return Result<DeformShaderValues>::failure("deform shader: the camera is not finite");
  if (camera.width < 1 || camera.height < 1 || camera.width > kMaxViewportPx || camera.height > kMaxViewportPx)
    return Result<DeformShaderValues>::failure("deform shader: viewport " + std::to_string(camera.width) + " x " +
                                               std::to_string(camera.height) + " is outside 1 .. " +
                                               std::to_string(kMaxViewportPx));
  DeformShaderValues s;
  const Mat4& v = camera.view;
  // The eye from the view matrix, -R^T t (CameraView::eye may be unset): the origin of the
  // camera-relative coordinates.
  std::array<double, 3> eyeEnu{};
  for (int c = 0; c < 3; ++c)
    for (int r = 0; r < 3; ++r)
      eyeEnu[static_cast<std::size_t>(c)] -=
          v[static_cast<std::size_t>(c * 4 + r)] * v[static_cast<std::size_t>(12 + r)];
  for (int a = 0; a < 3; ++a) {
    const double eye = eyeEnu[static_cast<std::size_t>(a)];
    s.eyeHigh[static_cast<std::size_t>(a)] = static_cast<float>(eye);
    s.eyeLow[static_cast<std::size_t>(a)] = static_cast<float>(eye - static_cast<double>(static_cast<float>(eye)));
  }
  // uViewRotation: column c of the view's 3 x 3 is v[4c .. 4c + 2], as GLSL's mat3 columns.
  for (int c = 0; c < 3; ++c)
    for (int r = 0; r < 3; ++r)
      s.viewRotation[static_cast<std::size_t>(c * 3 + r)] = static_cast<float>(v[static_cast<std::size_t>(c * 4 + r)]);
  // view * eye, in double: R eye + t, which cancels to ~0 for a rigid view, and keeps any other
  // view exact (s_eye = R (s - eye) + view * eye for every eye).
  for (int r = 0; r < 3; ++r) {
    double o = v[static_cast<std::size_t>(12 + r)];
    for (int c = 0; c < 3; ++c) o += v[static_cast<std::size_t>(c * 4 + r)] * eyeEnu[static_cast<std::size_t>(c)];
    s.viewOffset[static_cast<std::size_t>(r)] = static_cast<float>(o);
  }
  for (std::size_t k = 0; k < 16; ++k) s.projection[k] = static_cast<float>(camera.projection[k]);
  s.viewport = {static_cast<float>(camera.width), static_cast<float>(camera.height)};
  const Mat4& p = camera.projection;
  s.affineProjection = p[3] == 0 && p[7] == 0 && p[11] == 0 && p[15] == 1;
  s.texels = kZeroTexel;

  if (deformation == nullptr) return {s, {}};
  const ViewDeformation& d = *deformation;
  if (!sameCamera(d.camera, camera))
    return Result<DeformShaderValues>::failure(
        "deform shader: the deformation's camera is not the frame's (view, projection and viewport must be equal)");
  const SampledField& f = d.flattening;
  if (f.nx < 2 || f.ny < 2 || !unprojectable(camera.projection)) return {s, {}};  // no field: the identity
  if (f.nx > kMaxFieldSamples || f.ny > kMaxFieldSamples)
    return Result<DeformShaderValues>::failure("deform shader: the field has " + std::to_string(f.nx) + " x " +
                                               std::to_string(f.ny) + " samples, more than " +
                                               std::to_string(kMaxFieldSamples) + " on a side");
  if (f.v.size() != static_cast<std::size_t>(f.nx) * static_cast<std::size_t>(f.ny))
    return Result<DeformShaderValues>::failure("deform shader: the field has " + std::to_string(f.v.size()) +
                                               " values for " + std::to_string(f.nx) + " x " + std::to_string(f.ny) +
                                               " samples");
  if (!std::isfinite(f.x0) || !std::isfinite(f.y0) || !std::isfinite(f.step) || !(f.step > 0) ||
      !std::isfinite(d.planeHeightM))
    return Result<DeformShaderValues>::failure(
        "deform shader: the field's origin, step or plane height is not finite "
        "and positive");
  float lo = 0, hi = 0;  // 0 is in the range: the field is 0 outside its samples
  for (const float x : f.v) {
    if (!std::isfinite(x))
      return Result<DeformShaderValues>::failure("deform shader: the field holds a non-finite value");
    lo = std::min(lo, x);
    hi = std::max(hi, x);
  }
  s.flatteningRange = {lo, hi};
  s.fieldSize = {f.nx, f.ny};
  s.fieldOrigin = {static_cast<float>(f.x0 - eyeEnu[0]), static_cast<float>(f.y0 - eyeEnu[1])};
  s.fieldStep = static_cast<float>(f.step);
  s.planeHeight = static_cast<float>(d.planeHeightM - eyeEnu[2]);
  s.textureWidth = f.nx;
  s.textureHeight = f.ny;
  s.texels = f.v;
  return {s, {}};
}

}  // namespace clearroute
