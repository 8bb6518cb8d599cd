// The GL renderer (gl_renderer.h): OpenGL ES 3.0, headless EGL, the reference deformation shader
// (deform_shader.h; Takahashi et al. 2006, Sec. 6.1). Design notes: docs/design/gpu.md.
//
// A frame is three passes into one offscreen colour buffer:
//   1. terrain: depth-tested triangles; the fragment shader writes the colour and the window
//      depth's bits (R32UI), which ES 3.0 can read back and the next pass can sample;
//   2. lines: one instanced rectangle per segment; the fragment shader keeps the CPU renderer's
//      pixels and makes its depth-bias test against the terrain depth of pass 1;
//   3. the car, on top.
// Then the colour and the depth bits are read back and flipped to rows top to bottom.
#include <clearroute/car_wedge.h>
#include <clearroute/deform_shader.h>
#include <clearroute/gl_renderer.h>

#include "egl_context.h"

#include <GLES3/gl3.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <list>
#include <string>
#include <unordered_map>
#include <utility>
#include <vector>

namespace clearroute {
namespace {

using detail::EglContext;

using Clock = std::chrono::steady_clock;
double msSince(Clock::time_point t) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t).count();
}

std::string glErrorName(GLenum e) {
  switch (e) {
    case GL_INVALID_ENUM:
      return "GL_INVALID_ENUM";
    case GL_INVALID_VALUE:
      return "GL_INVALID_VALUE";
    case GL_INVALID_OPERATION:
      return "GL_INVALID_OPERATION";
    case GL_INVALID_FRAMEBUFFER_OPERATION:
      return "GL_INVALID_FRAMEBUFFER_OPERATION";
    case GL_OUT_OF_MEMORY:
      return "GL_OUT_OF_MEMORY";
    default:
      return "GL error " + std::to_string(e);
  }
}

// Appends the pending GL errors (if any) to `errors`, naming the step; true when there were none.
bool checkGl(ErrorList& errors, const char* step) {
  bool ok = true;
  for (GLenum e = glGetError(); e != GL_NO_ERROR; e = glGetError()) {
    errors.addError(std::string("gl: ") + step + ": " + glErrorName(e));
    ok = false;
  }
  return ok;
}

// Attribute locations, bound before linking so vertex arrays need no lookups.
constexpr GLuint kPosition = 0, kNormal = 1, kTexcoord = 2;     // terrain
constexpr GLuint kStart = 0, kEnd = 1, kColor = 2, kStyle = 3;  // lines
constexpr GLuint kOffset = 0;                                   // car
// Texture units.
constexpr GLint kFieldUnit = 0, kTextureUnit = 1, kDepthUnit = 2;

// A shader's or program's info log (glGetShaderiv / glGetShaderInfoLog or the program pair).
template <typename GetIv, typename GetLog>
std::string infoLog(GLuint object, GetIv getIv, GetLog getLog) {
  GLint length = 0;
  getIv(object, GL_INFO_LOG_LENGTH, &length);
  std::string log(static_cast<std::size_t>(std::max(length, 1)), '\0');
  getLog(object, length, nullptr, log.data());
  return log.c_str();
}

GLuint compileShader(GLenum type, const std::string& source, const char* name, std::string& error) {
  const GLuint shader = glCreateShader(type);
  const char* text = source.c_str();
  glShaderSource(shader, 1, &text, nullptr);
  glCompileShader(shader);
  GLint ok = GL_FALSE;
  glGetShaderiv(shader, GL_COMPILE_STATUS, &ok);
  if (ok == GL_TRUE) return shader;
  error = std::string(name) + (type == GL_VERTEX_SHADER ? " vertex" : " fragment") +
          " shader: " + infoLog(shader, glGetShaderiv, glGetShaderInfoLog);
  glDeleteShader(shader);
  return 0;
}

GLuint linkProgram(const GlslProgram& source, const char* name,
                   std::span<const std::pair<GLuint, const char*>> attributes, bool captureClip, std::string& error) {
  const GLuint vs = compileShader(GL_VERTEX_SHADER, source.vertex, name, error);
  if (vs == 0) return 0;
  const GLuint fs = compileShader(GL_FRAGMENT_SHADER, source.fragment, name, error);
  if (fs == 0) {
    glDeleteShader(vs);
    return 0;
  }
  const GLuint program = glCreateProgram();
  glAttachShader(program, vs);
  glAttachShader(program, fs);
  for (const auto& [location, attribute] : attributes) glBindAttribLocation(program, location, attribute);
  if (captureClip) {
    const char* varyings[] = {"gl_Position"};
    glTransformFeedbackVaryings(program, 1, varyings, GL_INTERLEAVED_ATTRIBS);
  }
  glLinkProgram(program);
  glDeleteShader(vs);
  glDeleteShader(fs);
  GLint ok = GL_FALSE;
  glGetProgramiv(program, GL_LINK_STATUS, &ok);
  if (ok == GL_TRUE) return program;
  error = std::string(name) + " program: " + infoLog(program, glGetProgramiv, glGetProgramInfoLog);
  glDeleteProgram(program);
  return 0;
}

// The locations of deform.glsl's uniforms in one program (-1 where the linker dropped one).
struct DeformLocations {
  GLint eyeHigh = -1, eyeLow = -1, viewRotation = -1, viewOffset = -1, projection = -1, flattening = -1, fieldSize = -1,
        fieldOrigin = -1, fieldStep = -1, planeHeight = -1;

  explicit DeformLocations(GLuint p = 0) {
    if (p == 0) return;
    eyeHigh = glGetUniformLocation(p, "uEyeHigh");
    eyeLow = glGetUniformLocation(p, "uEyeLow");
    viewRotation = glGetUniformLocation(p, "uViewRotation");
    viewOffset = glGetUniformLocation(p, "uViewOffset");
    projection = glGetUniformLocation(p, "uProjection");
    flattening = glGetUniformLocation(p, "uFlattening");
    fieldSize = glGetUniformLocation(p, "uFieldSize");
    fieldOrigin = glGetUniformLocation(p, "uFieldOrigin");
    fieldStep = glGetUniformLocation(p, "uFieldStep");
    planeHeight = glGetUniformLocation(p, "uPlaneHeight");
  }

  // The program must be in use.
  void set(const DeformShaderValues& v) const {
    glUniform3fv(eyeHigh, 1, v.eyeHigh.data());
    glUniform3fv(eyeLow, 1, v.eyeLow.data());
    glUniformMatrix3fv(viewRotation, 1, GL_FALSE, v.viewRotation.data());
    glUniform3fv(viewOffset, 1, v.viewOffset.data());
    glUniformMatrix4fv(projection, 1, GL_FALSE, v.projection.data());
    glUniform1i(flattening, kFieldUnit);
    glUniform2i(fieldSize, v.fieldSize[0], v.fieldSize[1]);
    glUniform2fv(fieldOrigin, 1, v.fieldOrigin.data());
    glUniform1f(fieldStep, v.fieldStep);
    glUniform1f(planeHeight, v.planeHeight);
  }
};

bool validImage(const Image* img) {
  return img != nullptr && img->width > 0 && img->height > 0 &&
         img->rgb.size() == static_cast<std::size_t>(img->width) * static_cast<std::size_t>(img->height) * 3;
}

// What a cached mesh was made from: a key whose mesh no longer matches is uploaded again.
struct MeshIdentity {
  const float* positions = nullptr;
  const float* normals = nullptr;
  const float* texcoords = nullptr;
  const std::uint32_t* indices = nullptr;
  std::size_t positionCount = 0, normalCount = 0, texcoordCount = 0, indexCount = 0;
  const Image* texture = nullptr;
  int textureWidth = 0, textureHeight = 0;
  friend bool operator==(const MeshIdentity&, const MeshIdentity&) = default;
};

MeshIdentity identityOf(const RenderMesh& m) {
  const bool textured = validImage(m.texture);
  return {m.positions.data(),
          m.normals.data(),
          m.texcoords.data(),
          m.indices.data(),
          m.positions.size(),
          m.normals.size(),
          m.texcoords.size(),
          m.indices.size(),
          m.texture,
          textured ? m.texture->width : 0,
          textured ? m.texture->height : 0};
}

// A run of a mesh's triangles (kClusterTriangles of them, render.h) and the box of its original
// vertices, for culling runs off screen before the GPU transforms them.
struct Run {
  std::uint32_t firstIndex = 0, indexCount = 0;
  std::array<float, 3> lo{}, hi{};
};

struct MeshEntry {
  MeshIdentity identity;
  std::vector<Run> runs;
  GLuint vao = 0, vertexBuffer = 0, indexBuffer = 0, texture = 0;
  GLsizei indexCount = 0;
  bool hasNormals = false, textured = false;
  int textureWidth = 0, textureHeight = 0;
  std::size_t bytes = 0;
  std::uint64_t lastFrame = 0;
  std::list<std::uint64_t>::iterator lru;
};

// One line segment as the line program's instance attributes.
struct Segment {
  float start[3];
  float end[3];
  std::uint8_t color[4];
  float style[4];  // width px, depth bias m, depth tested (0, or 1 + slope bias px), through the field
};
static_assert(sizeof(Segment) == 44);

// What can be left out of a frame before the GPU transforms it: runs of terrain triangles and
// line segments wholly off screen. The frustum's planes as world half-spaces a . p + d >= 0 (left,
// right, bottom, top, near, far), as render.h's MeshClusters culling uses them. With a field, a
// drawn point r lies on the screen between p and q (phi in [0, 1]) at the eye depth of s, so
// geometry is off screen when its box and the box's drop to the car's plane are both outside one
// side plane, or its box alone is outside the near or far plane.
struct Culling {
  Mat4 viewProj{};
  double width = 1, height = 1;
  bool enabled = true;
  bool depthPlanes = true;  // r keeps the clip z of s (the projection's z row has no x or y terms)
  bool field = false;       // the field is on: side planes test the box spread down to the car's plane
  double planeU = 0;

  Culling(const CameraView& c, const DeformShaderValues& v, const ViewDeformation* d)
      : viewProj(multiply(c.projection, c.view)), width(c.width), height(c.height) {
    if (d == nullptr || v.fieldSize[0] < 2) return;
    field = true;
    planeU = d->planeHeightM;
    depthPlanes = c.projection[2] == 0 && c.projection[6] == 0;
    enabled = v.flatteningRange[0] >= 0 && v.flatteningRange[1] <= 1;
  }

  // Plane k (0..5) widened by marginPx on screen (side planes only): clip w * (1 + 2 margin /
  // size) +- x or y, w +- z.
  std::array<double, 4> plane(int k, double marginPx) const {
    const double grow = 1 + 2 * marginPx / (k < 2 ? width : height);
    const int axis = k / 2;  // x, y, z
    const double sign = k % 2 == 0 ? 1 : -1;
    std::array<double, 4> q{};
    for (std::size_t c = 0; c < 4; ++c)
      q[c] = viewProj[4 * c + 3] * (k < 4 ? grow : 1) + sign * viewProj[4 * c + static_cast<std::size_t>(axis)];
    return q;
  }

  // True when no point of the box lo .. hi lies inside plane q (by a margin far above the float
  // rounding of the vertices).
  static bool outside(const std::array<double, 4>& q, const std::array<double, 3>& lo,
                      const std::array<double, 3>& hi) {
    double reach = q[3], scale = std::abs(q[3]);
    for (std::size_t a = 0; a < 3; ++a) {
      reach += q[a] * (q[a] > 0 ? hi[a] : lo[a]);
      scale += std::abs(q[a]) * std::max(std::abs(lo[a]), std::abs(hi[a]));
    }
    return reach < -1e-6 * scale;
  }

  // Geometry in the box lo .. hi, drawn up to marginPx beyond its points, through the field or not.
  bool culled(std::array<double, 3> lo, std::array<double, 3> hi, double marginPx, bool throughField,
              bool testFar) const {
    if (!enabled) return false;
    if (depthPlanes && (outside(plane(4, 0), lo, hi) || (testFar && outside(plane(5, 0), lo, hi)))) return true;
    if (field && throughField) lo[2] = std::min(lo[2], planeU), hi[2] = std::max(hi[2], planeU);
    for (int k = 0; k < 4; ++k)
      if (outside(plane(k, marginPx), lo, hi)) return true;
    return false;
  }

  bool culled(const Run& r) const {
    return culled({r.lo[0], r.lo[1], r.lo[2]}, {r.hi[0], r.hi[1], r.hi[2]}, 0, true, true);
  }
};

}  // namespace

// The skirt bit, then the level (5 bits: kMaxTileLevel is 24), then x and y, 29 bits each with
// their sign, as the tile cache keys tiles.
std::uint64_t glMeshKey(TileAddress a, bool skirt) {
  constexpr std::uint64_t kMask = (std::uint64_t{1} << 29) - 1;
  return (static_cast<std::uint64_t>(skirt ? 1 : 0) << 63) | (static_cast<std::uint64_t>(a.level) << 58) |
         ((static_cast<std::uint64_t>(a.x) & kMask) << 29) | (static_cast<std::uint64_t>(a.y) & kMask);
}

struct GlRenderer::State {
  std::unique_ptr<EglContext> egl;
  GlRendererOptions options;
  GLint maxTextureSize = 0, maxRenderbufferSize = 0, maxViewport[2] = {0, 0};

  GLuint terrainProgram = 0, lineProgram = 0, carProgram = 0;
  DeformLocations terrainDeform, lineDeform, carDeform;
  GLint tSun = -1, tAmbient = -1, tShaded = -1, tTexture = -1, tTextureSize = -1, tTextured = -1, tBaseColor = -1;
  GLint lViewport = -1, lProjection = -1, lAffine = -1, lDepthBits = -1;
  GLint cCar = -1, cColor = -1;

  // The offscreen target at the last frame's size.
  int width = 0, height = 0;
  GLuint terrainFbo = 0, lineFbo = 0, colorBuffer = 0, depthBuffer = 0, depthBits = 0;
  GLenum colorReadType = GL_UNSIGNED_INT;    // RGBA_INTEGER with UNSIGNED_BYTE when offered, else UNSIGNED_INT
  GLenum depthReadFormat = GL_RGBA_INTEGER;  // RED_INTEGER when offered

  GLuint fieldTexture = 0;
  int fieldWidth = 0, fieldHeight = 0;
  GLuint lineVao = 0, lineBuffer = 0, carVao = 0, carBuffer = 0;
  std::size_t lineCapacity = 0;
  GLuint feedbackVao = 0, feedbackInput = 0, feedbackOutput = 0;

  std::unordered_map<std::uint64_t, MeshEntry> meshes;
  std::list<std::uint64_t> lru;  // most recently drawn first
  GlCacheStats stats;
  GlFrameTimings timings;
  std::uint64_t frame = 0;

  // Scratch reused from frame to frame.
  std::vector<Segment> segments;
  std::vector<std::uint8_t> readBytes;
  std::vector<std::uint32_t> readWords;
  std::vector<float> interleaved;
  std::vector<std::uint32_t> indices;

  ~State() {
    std::string error;
    if (!egl || !egl->makeCurrent(error)) return;  // the context is gone: so are its objects
    for (auto& [key, e] : meshes) release(e);
    const GLuint programs[] = {terrainProgram, lineProgram, carProgram};
    for (const GLuint p : programs)
      if (p != 0) glDeleteProgram(p);
    destroyTarget();
    const GLuint textures[] = {fieldTexture};
    glDeleteTextures(1, textures);
    const GLuint arrays[] = {lineVao, carVao, feedbackVao};
    glDeleteVertexArrays(3, arrays);
    const GLuint buffers[] = {lineBuffer, carBuffer, feedbackInput, feedbackOutput};
    glDeleteBuffers(4, buffers);
  }

  static void release(MeshEntry& e) {
    glDeleteVertexArrays(1, &e.vao);
    glDeleteBuffers(1, &e.vertexBuffer);
    glDeleteBuffers(1, &e.indexBuffer);
    if (e.texture != 0) glDeleteTextures(1, &e.texture);
  }

  void destroyTarget() {
    glDeleteFramebuffers(1, &terrainFbo);
    glDeleteFramebuffers(1, &lineFbo);
    glDeleteRenderbuffers(1, &colorBuffer);
    glDeleteRenderbuffers(1, &depthBuffer);
    glDeleteTextures(1, &depthBits);
    terrainFbo = lineFbo = colorBuffer = depthBuffer = depthBits = 0;
    width = height = 0;
  }

  ErrorList compilePrograms();
  ErrorList ensureTarget(int w, int h);
  void uploadField(const DeformShaderValues& v);
  const MeshEntry* meshFor(const GlMesh& mesh, ErrorList& errors);
  void evictOverBudget();
  void buildSegments(const GlScene& scene, const Culling& culling);
  void readBack(const GlReadback& what, FrameBuffers& out);
};

ErrorList GlRenderer::State::compilePrograms() {
  ErrorList errors;
  std::string error;
  const std::pair<GLuint, const char*> terrainAttributes[] = {
      {kPosition, "aPosition"}, {kNormal, "aNormal"}, {kTexcoord, "aTexcoord"}};
  const std::pair<GLuint, const char*> lineAttributes[] = {
      {kStart, "aStart"}, {kEnd, "aEnd"}, {kColor, "aColor"}, {kStyle, "aStyle"}};
  const std::pair<GLuint, const char*> carAttributes[] = {{kOffset, "aOffset"}};
  // The terrain program captures gl_Position for clipPositions: the one program that draws.
  terrainProgram = linkProgram(clearroute::terrainProgram(), "terrain", terrainAttributes, true, error);
  if (terrainProgram != 0) lineProgram = linkProgram(clearroute::lineProgram(), "line", lineAttributes, false, error);
  if (lineProgram != 0) carProgram = linkProgram(clearroute::carProgram(), "car", carAttributes, false, error);
  if (carProgram == 0) {
    errors.addError("gl: " + error);
    return errors;
  }
  terrainDeform = DeformLocations(terrainProgram);
  lineDeform = DeformLocations(lineProgram);
  carDeform = DeformLocations(carProgram);
  tSun = glGetUniformLocation(terrainProgram, "uSun");
  tAmbient = glGetUniformLocation(terrainProgram, "uAmbient");
  tShaded = glGetUniformLocation(terrainProgram, "uShaded");
  tTexture = glGetUniformLocation(terrainProgram, "uTexture");
  tTextureSize = glGetUniformLocation(terrainProgram, "uTextureSize");
  tTextured = glGetUniformLocation(terrainProgram, "uTextured");
  tBaseColor = glGetUniformLocation(terrainProgram, "uBaseColor");
  lViewport = glGetUniformLocation(lineProgram, "uViewport");
  lProjection = glGetUniformLocation(lineProgram, "uProjection");
  lAffine = glGetUniformLocation(lineProgram, "uAffineProjection");
  lDepthBits = glGetUniformLocation(lineProgram, "uDepthBits");
  cCar = glGetUniformLocation(carProgram, "uCar");
  cColor = glGetUniformLocation(carProgram, "uColor");

  // The field texture (R32F, texelFetch only), the line and car vertex arrays.
  glGenTextures(1, &fieldTexture);
  glBindTexture(GL_TEXTURE_2D, fieldTexture);
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_NEAREST);
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_NEAREST);
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAX_LEVEL, 0);

  glGenVertexArrays(1, &lineVao);
  glGenBuffers(1, &lineBuffer);
  glBindVertexArray(lineVao);
  glBindBuffer(GL_ARRAY_BUFFER, lineBuffer);
  const auto stride = static_cast<GLsizei>(sizeof(Segment));
  glEnableVertexAttribArray(kStart);
  glVertexAttribPointer(kStart, 3, GL_FLOAT, GL_FALSE, stride, reinterpret_cast<const void*>(offsetof(Segment, start)));
  glEnableVertexAttribArray(kEnd);
  glVertexAttribPointer(kEnd, 3, GL_FLOAT, GL_FALSE, stride, reinterpret_cast<const void*>(offsetof(Segment, end)));
  glEnableVertexAttribArray(kColor);
  glVertexAttribIPointer(kColor, 4, GL_UNSIGNED_BYTE, stride, reinterpret_cast<const void*>(offsetof(Segment, color)));
  glEnableVertexAttribArray(kStyle);
  glVertexAttribPointer(kStyle, 4, GL_FLOAT, GL_FALSE, stride, reinterpret_cast<const void*>(offsetof(Segment, style)));
  for (const GLuint a : {kStart, kEnd, kColor, kStyle}) glVertexAttribDivisor(a, 1);

  glGenVertexArrays(1, &carVao);
  glGenBuffers(1, &carBuffer);
  glBindVertexArray(carVao);
  glBindBuffer(GL_ARRAY_BUFFER, carBuffer);
  glBufferData(GL_ARRAY_BUFFER, 6 * sizeof(float), nullptr, GL_DYNAMIC_DRAW);
  glEnableVertexAttribArray(kOffset);
  glVertexAttribPointer(kOffset, 2, GL_FLOAT, GL_FALSE, 0, nullptr);
  glBindVertexArray(0);

  glGetIntegerv(GL_MAX_TEXTURE_SIZE, &maxTextureSize);
  glGetIntegerv(GL_MAX_RENDERBUFFER_SIZE, &maxRenderbufferSize);
  glGetIntegerv(GL_MAX_VIEWPORT_DIMS, maxViewport);
  checkGl(errors, "setting up");
  return errors;
}

ErrorList GlRenderer::State::ensureTarget(int w, int h) {
  ErrorList errors;
  if (w == width && h == height && terrainFbo != 0) return errors;
  destroyTarget();
  if (w > maxRenderbufferSize || h > maxRenderbufferSize || w > maxViewport[0] || h > maxViewport[1]) {
    errors.addError("gl: viewport " + std::to_string(w) + " x " + std::to_string(h) + " exceeds the GL's limit of " +
                    std::to_string(std::min({maxRenderbufferSize, maxViewport[0], maxViewport[1]})));
    return errors;
  }
  glGenRenderbuffers(1, &colorBuffer);
  glBindRenderbuffer(GL_RENDERBUFFER, colorBuffer);
  glRenderbufferStorage(GL_RENDERBUFFER, GL_RGBA8UI, w, h);
  glGenRenderbuffers(1, &depthBuffer);
  glBindRenderbuffer(GL_RENDERBUFFER, depthBuffer);
  glRenderbufferStorage(GL_RENDERBUFFER, GL_DEPTH_COMPONENT32F, w, h);
  glGenTextures(1, &depthBits);
  glBindTexture(GL_TEXTURE_2D, depthBits);
  glTexStorage2D(GL_TEXTURE_2D, 1, GL_R32UI, w, h);
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_NEAREST);
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_NEAREST);

  glGenFramebuffers(1, &terrainFbo);
  glBindFramebuffer(GL_FRAMEBUFFER, terrainFbo);
  glFramebufferRenderbuffer(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_RENDERBUFFER, colorBuffer);
  glFramebufferTexture2D(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT1, GL_TEXTURE_2D, depthBits, 0);
  glFramebufferRenderbuffer(GL_FRAMEBUFFER, GL_DEPTH_ATTACHMENT, GL_RENDERBUFFER, depthBuffer);
  const GLenum both[] = {GL_COLOR_ATTACHMENT0, GL_COLOR_ATTACHMENT1};
  glDrawBuffers(2, both);
  const GLenum terrainStatus = glCheckFramebufferStatus(GL_FRAMEBUFFER);
  // What glReadPixels takes besides the always-allowed RGBA_INTEGER / UNSIGNED_INT.
  GLint format = 0, type = 0;
  glReadBuffer(GL_COLOR_ATTACHMENT0);
  glGetIntegerv(GL_IMPLEMENTATION_COLOR_READ_FORMAT, &format);
  glGetIntegerv(GL_IMPLEMENTATION_COLOR_READ_TYPE, &type);
  colorReadType = format == GL_RGBA_INTEGER && type == GL_UNSIGNED_BYTE ? GL_UNSIGNED_BYTE : GL_UNSIGNED_INT;
  glReadBuffer(GL_COLOR_ATTACHMENT1);
  glGetIntegerv(GL_IMPLEMENTATION_COLOR_READ_FORMAT, &format);
  glGetIntegerv(GL_IMPLEMENTATION_COLOR_READ_TYPE, &type);
  depthReadFormat = format == GL_RED_INTEGER && type == GL_UNSIGNED_INT ? GL_RED_INTEGER : GL_RGBA_INTEGER;

  // The line pass draws colour only, and samples depthBits, so it must not be attached there.
  glGenFramebuffers(1, &lineFbo);
  glBindFramebuffer(GL_FRAMEBUFFER, lineFbo);
  glFramebufferRenderbuffer(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_RENDERBUFFER, colorBuffer);
  const GLenum first[] = {GL_COLOR_ATTACHMENT0};
  glDrawBuffers(1, first);
  const GLenum lineStatus = glCheckFramebufferStatus(GL_FRAMEBUFFER);
  if (terrainStatus != GL_FRAMEBUFFER_COMPLETE || lineStatus != GL_FRAMEBUFFER_COMPLETE) {
    errors.addError("gl: the offscreen framebuffer (RGBA8UI, R32UI, DEPTH_COMPONENT32F) is incomplete");
    destroyTarget();
    return errors;
  }
  if (!checkGl(errors, "making the offscreen framebuffer")) {
    destroyTarget();
    return errors;
  }
  width = w;
  height = h;
  return errors;
}

void GlRenderer::State::uploadField(const DeformShaderValues& v) {
  glActiveTexture(GL_TEXTURE0 + kFieldUnit);
  glBindTexture(GL_TEXTURE_2D, fieldTexture);
  glPixelStorei(GL_UNPACK_ALIGNMENT, 4);
  if (v.textureWidth != fieldWidth || v.textureHeight != fieldHeight) {
    glTexImage2D(GL_TEXTURE_2D, 0, GL_R32F, v.textureWidth, v.textureHeight, 0, GL_RED, GL_FLOAT, v.texels.data());
    fieldWidth = v.textureWidth;
    fieldHeight = v.textureHeight;
  } else {
    glTexSubImage2D(GL_TEXTURE_2D, 0, 0, 0, v.textureWidth, v.textureHeight, GL_RED, GL_FLOAT, v.texels.data());
  }
}

const MeshEntry* GlRenderer::State::meshFor(const GlMesh& mesh, ErrorList& errors) {
  const RenderMesh& m = mesh.mesh;
  const MeshIdentity identity = identityOf(m);
  auto found = meshes.find(mesh.key);
  if (found != meshes.end() && found->second.identity == identity) {
    MeshEntry& e = found->second;
    lru.splice(lru.begin(), lru, e.lru);
    e.lastFrame = frame;
    ++stats.hits;
    return &e;
  }
  const auto started = Clock::now();
  struct AddTime {
    double& to;
    Clock::time_point from;
    ~AddTime() { to += msSince(from); }
  } addTime{timings.uploadMs, started};
  if (found != meshes.end()) {  // the key's mesh changed: drop the old upload
    stats.bytes -= found->second.bytes;
    release(found->second);
    lru.erase(found->second.lru);
    meshes.erase(found);
  }

  // Interleaved position, normal, texcoord; bad data as the CPU renderer treats it: triangles
  // with an index out of range or a non-finite vertex are dropped; missing or non-finite normals
  // and texture coordinates become 0 (the mesh is then unshaded or untextured as a whole).
  const std::size_t nv = m.positions.size() / 3;
  const bool hasNormals = m.normals.size() >= nv * 3;
  const bool hasUv = m.texcoords.size() >= nv * 2;
  const bool textured = hasUv && validImage(m.texture);
  if (textured && (m.texture->width > maxTextureSize || m.texture->height > maxTextureSize)) {
    errors.addError("gl: mesh texture " + std::to_string(m.texture->width) + " x " + std::to_string(m.texture->height) +
                    " exceeds GL_MAX_TEXTURE_SIZE " + std::to_string(maxTextureSize));
    return nullptr;
  }
  interleaved.resize(nv * 8);
  std::vector<std::uint8_t> finiteVertex(nv);
  auto finiteOr0 = [](float v) { return std::isfinite(v) ? v : 0.0f; };
  for (std::size_t i = 0; i < nv; ++i) {
    float* o = interleaved.data() + i * 8;
    const float* p = m.positions.data() + 3 * i;
    finiteVertex[i] = std::isfinite(p[0]) && std::isfinite(p[1]) && std::isfinite(p[2]);
    o[0] = p[0], o[1] = p[1], o[2] = p[2];
    for (int k = 0; k < 3; ++k)
      o[3 + k] = hasNormals ? finiteOr0(m.normals[3 * i + static_cast<std::size_t>(k)]) : 0.0f;
    for (int k = 0; k < 2; ++k) o[6 + k] = hasUv ? finiteOr0(m.texcoords[2 * i + static_cast<std::size_t>(k)]) : 0.0f;
  }
  indices.clear();
  for (std::size_t t = 0; t + 2 < m.indices.size(); t += 3) {
    const std::uint32_t a = m.indices[t], b = m.indices[t + 1], c = m.indices[t + 2];
    if (a >= nv || b >= nv || c >= nv || !finiteVertex[a] || !finiteVertex[b] || !finiteVertex[c]) continue;
    indices.insert(indices.end(), {a, b, c});
  }

  MeshEntry e;
  const MeshClusters clusters = buildMeshClusters(indices);
  for (std::size_t c = 0; c < clusters.firstTriangle.size(); ++c) {
    const std::size_t v0 = clusters.firstVertex[c];
    const std::size_t v1 = c + 1 < clusters.firstVertex.size() ? clusters.firstVertex[c + 1] : clusters.vertices.size();
    const std::size_t t1 = c + 1 < clusters.firstTriangle.size() ? clusters.firstTriangle[c + 1] : indices.size() / 3;
    Run run;
    run.firstIndex = 3 * clusters.firstTriangle[c];
    run.indexCount = static_cast<std::uint32_t>(3 * t1) - run.firstIndex;
    run.lo = {INFINITY, INFINITY, INFINITY};
    run.hi = {-INFINITY, -INFINITY, -INFINITY};
    for (std::size_t i = v0; i < v1; ++i)
      for (std::size_t a = 0; a < 3; ++a) {
        const float x = m.positions[3 * clusters.vertices[i] + a];
        run.lo[a] = std::min(run.lo[a], x);
        run.hi[a] = std::max(run.hi[a], x);
      }
    e.runs.push_back(run);
  }
  e.identity = identity;
  e.hasNormals = hasNormals;
  e.textured = textured;
  e.indexCount = static_cast<GLsizei>(indices.size());
  glGenVertexArrays(1, &e.vao);
  glBindVertexArray(e.vao);
  glGenBuffers(1, &e.vertexBuffer);
  glBindBuffer(GL_ARRAY_BUFFER, e.vertexBuffer);
  glBufferData(GL_ARRAY_BUFFER, static_cast<GLsizeiptr>(interleaved.size() * sizeof(float)), interleaved.data(),
               GL_STATIC_DRAW);
  const auto stride = static_cast<GLsizei>(8 * sizeof(float));
  glEnableVertexAttribArray(kPosition);
  glVertexAttribPointer(kPosition, 3, GL_FLOAT, GL_FALSE, stride, nullptr);
  glEnableVertexAttribArray(kNormal);
  glVertexAttribPointer(kNormal, 3, GL_FLOAT, GL_FALSE, stride, reinterpret_cast<const void*>(3 * sizeof(float)));
  glEnableVertexAttribArray(kTexcoord);
  glVertexAttribPointer(kTexcoord, 2, GL_FLOAT, GL_FALSE, stride, reinterpret_cast<const void*>(6 * sizeof(float)));
  glGenBuffers(1, &e.indexBuffer);
  glBindBuffer(GL_ELEMENT_ARRAY_BUFFER, e.indexBuffer);
  glBufferData(GL_ELEMENT_ARRAY_BUFFER, static_cast<GLsizeiptr>(indices.size() * sizeof(std::uint32_t)), indices.data(),
               GL_STATIC_DRAW);
  glBindVertexArray(0);
  e.bytes = interleaved.size() * sizeof(float) + indices.size() * sizeof(std::uint32_t);
  if (textured) {
    e.textureWidth = m.texture->width;
    e.textureHeight = m.texture->height;
    glGenTextures(1, &e.texture);
    glActiveTexture(GL_TEXTURE0 + kTextureUnit);
    glBindTexture(GL_TEXTURE_2D, e.texture);
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_NEAREST);
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_NEAREST);
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAX_LEVEL, 0);
    glPixelStorei(GL_UNPACK_ALIGNMENT, 1);
    glTexImage2D(GL_TEXTURE_2D, 0, GL_RGB8UI, e.textureWidth, e.textureHeight, 0, GL_RGB_INTEGER, GL_UNSIGNED_BYTE,
                 m.texture->rgb.data());
    e.bytes += m.texture->rgb.size() + static_cast<std::size_t>(e.textureWidth) * e.textureHeight;  // RGBX storage
  }
  if (!checkGl(errors, "uploading a mesh")) {
    release(e);
    return nullptr;
  }
  lru.push_front(mesh.key);
  e.lru = lru.begin();
  e.lastFrame = frame;
  ++stats.uploads;
  stats.bytes += e.bytes;
  return &meshes.emplace(mesh.key, e).first->second;
}

void GlRenderer::State::evictOverBudget() {
  while (stats.bytes > options.meshBudgetBytes && !lru.empty()) {
    const auto it = meshes.find(lru.back());
    if (it == meshes.end() || it->second.lastFrame == frame) break;  // the rest were drawn this frame
    stats.bytes -= it->second.bytes;
    release(it->second);
    meshes.erase(it);
    lru.pop_back();
    ++stats.evictions;
  }
  stats.meshes = meshes.size();
}

void GlRenderer::State::buildSegments(const GlScene& scene, const Culling& culling) {
  segments.clear();
  auto add = [&](const RenderLine& line, bool throughField) {
    if (!(line.widthPx > 0) || !std::isfinite(line.widthPx)) return;
    const float bias = std::isfinite(line.depthBiasM) ? static_cast<float>(line.depthBiasM) : 0.0f;
    auto finite = [](const Enu& p) { return std::isfinite(p.e) && std::isfinite(p.n) && std::isfinite(p.u); };
    // A pixel is painted up to half the width from the segment; a pixel more is margin.
    const double marginPx = 0.5 * line.widthPx + 1;
    auto push = [&](const Enu& a, const Enu& b) {
      if (!finite(a) || !finite(b)) return;
      // Lines are clipped at the near plane only (render.h), so the far plane culls nothing.
      if (culling.culled({std::min(a.e, b.e), std::min(a.n, b.n), std::min(a.u, b.u)},
                         {std::max(a.e, b.e), std::max(a.n, b.n), std::max(a.u, b.u)}, marginPx, throughField, false))
        return;
      Segment s{};
      s.start[0] = static_cast<float>(a.e), s.start[1] = static_cast<float>(a.n), s.start[2] = static_cast<float>(a.u);
      s.end[0] = static_cast<float>(b.e), s.end[1] = static_cast<float>(b.n), s.end[2] = static_cast<float>(b.u);
      s.color[0] = line.rgb[0], s.color[1] = line.rgb[1], s.color[2] = line.rgb[2], s.color[3] = 255;
      s.style[0] = static_cast<float>(line.widthPx);
      s.style[1] = bias;
      // Depth tested: 1 + the slope bias in pixels (line.frag reads both from it); 0: not tested.
      s.style[2] = line.depthTested ? 1.0f + static_cast<float>(std::max(0.0, line.depthSlopeBiasPx)) : 0.0f;
      s.style[3] = throughField ? 1.0f : 0.0f;
      segments.push_back(s);
    };
    if (line.points.size() == 1) push(line.points[0], line.points[0]);
    for (std::size_t i = 0; i + 1 < line.points.size(); ++i) push(line.points[i], line.points[i + 1]);
  };
  for (const RenderLine& l : scene.lines) add(l, true);
  for (const RenderLine& l : scene.placedLines) add(l, false);
}

void GlRenderer::State::readBack(const GlReadback& what, FrameBuffers& out) {
  const std::size_t n = static_cast<std::size_t>(width) * static_cast<std::size_t>(height);
  out.color.width = width;
  out.color.height = height;
  out.color.rgb.resize(n * 3);
  glBindFramebuffer(GL_READ_FRAMEBUFFER, terrainFbo);
  glPixelStorei(GL_PACK_ALIGNMENT, 4);
  const auto w = static_cast<std::size_t>(width);
  if (what.color) {
    glReadBuffer(GL_COLOR_ATTACHMENT0);
    // GL rows go up from the bottom; ours go down from the top.
    auto copyRgb = [&](const auto* read) {
      for (int y = 0; y < height; ++y) {
        const auto* src = read + static_cast<std::size_t>(height - 1 - y) * w * 4;
        std::uint8_t* dst = out.color.rgb.data() + static_cast<std::size_t>(y) * w * 3;
        for (std::size_t x = 0; x < w; ++x)
          for (std::size_t k = 0; k < 3; ++k) dst[3 * x + k] = static_cast<std::uint8_t>(src[4 * x + k]);
      }
    };
    if (colorReadType == GL_UNSIGNED_BYTE) {
      readBytes.resize(n * 4);
      glReadPixels(0, 0, width, height, GL_RGBA_INTEGER, GL_UNSIGNED_BYTE, readBytes.data());
      copyRgb(readBytes.data());
    } else {
      readWords.resize(n * 4);
      glReadPixels(0, 0, width, height, GL_RGBA_INTEGER, GL_UNSIGNED_INT, readWords.data());
      copyRgb(readWords.data());
    }
  }
  if (what.depth) {
    glReadBuffer(GL_COLOR_ATTACHMENT1);
    const std::size_t channels = depthReadFormat == GL_RED_INTEGER ? 1 : 4;
    readWords.resize(n * channels);
    glReadPixels(0, 0, width, height, depthReadFormat, GL_UNSIGNED_INT, readWords.data());
    out.depth.resize(n);
    for (int y = 0; y < height; ++y) {
      const std::uint32_t* src = readWords.data() + static_cast<std::size_t>(height - 1 - y) * w * channels;
      float* dst = out.depth.data() + static_cast<std::size_t>(y) * w;
      for (std::size_t x = 0; x < w; ++x) std::memcpy(dst + x, src + x * channels, sizeof(float));
    }
  } else {
    out.depth.clear();
  }
}

GlRenderer::GlRenderer(std::unique_ptr<State> state) : state_(std::move(state)) {}
GlRenderer::~GlRenderer() = default;

Result<std::unique_ptr<GlRenderer>> GlRenderer::create(const GlRendererOptions& options) {
  auto egl = EglContext::open(options.preferHardware);
  if (!egl.ok()) return Result<std::unique_ptr<GlRenderer>>::failure("gl: " + egl.errors.joinedErrors());
  auto state = std::make_unique<State>();
  state->egl = std::move(*egl.value);
  state->options = options;
  const ErrorList e = state->compilePrograms();
  if (e.hasErrors()) {
    Result<std::unique_ptr<GlRenderer>> r;
    r.errors = e;
    return r;
  }
  return {std::unique_ptr<GlRenderer>(new GlRenderer(std::move(state))), {}};
}

const GlDeviceInfo& GlRenderer::device() const {
  return state_->egl->info();
}

GlCacheStats GlRenderer::cacheStats() const {
  return state_->stats;
}

const GlFrameTimings& GlRenderer::lastFrameTimings() const {
  return state_->timings;
}

void GlRenderer::finish() {
  std::string error;
  if (state_->egl->makeCurrent(error)) glFinish();
}

ErrorList GlRenderer::draw(const CameraView& camera, const GlScene& scene, const ShadingOptions& shading,
                           const ViewDeformation* deformation, FrameBuffers& out, GlReadback readback) {
  State& s = *state_;
  ErrorList errors;
  auto fail = [&] {
    out.color = Image{};
    out.depth.clear();
    return errors;
  };
  s.timings = {};
  std::string error;
  if (!s.egl->makeCurrent(error)) {
    errors.addError("gl: " + error);
    return fail();
  }
  auto t = Clock::now();
  const auto packed = packDeformation(camera, deformation);
  if (!packed.ok()) {
    errors.merge(packed.errors);
    return fail();
  }
  const DeformShaderValues& v = *packed.value;
  while (glGetError() != GL_NO_ERROR) {
    // errors a caller's own GL calls left on this context are not this frame's
  }
  errors.merge(s.ensureTarget(camera.width, camera.height));
  if (errors.hasErrors()) return fail();
  ++s.frame;
  s.uploadField(v);
  s.timings.fieldMs = msSince(t);
  t = Clock::now();

  // 1. Terrain.
  glBindFramebuffer(GL_FRAMEBUFFER, s.terrainFbo);
  glViewport(0, 0, camera.width, camera.height);
  glDisable(GL_BLEND);
  glDisable(GL_SCISSOR_TEST);
  glColorMask(GL_TRUE, GL_TRUE, GL_TRUE, GL_TRUE);
  const GLuint sky[4] = {shading.sky[0], shading.sky[1], shading.sky[2], 255};
  glClearBufferuiv(GL_COLOR, 0, sky);
  const float far = 1.0f;
  GLuint farBits[4] = {0, 0, 0, 0};
  std::memcpy(&farBits[0], &far, sizeof far);
  glClearBufferuiv(GL_COLOR, 1, farBits);
  glDepthMask(GL_TRUE);
  glClearBufferfv(GL_DEPTH, 0, &far);
  glEnable(GL_DEPTH_TEST);
  glDepthFunc(GL_LESS);
  if (shading.cullBackFaces) {
    glEnable(GL_CULL_FACE);
    glCullFace(GL_BACK);
    glFrontFace(GL_CCW);  // counter-clockwise seen from the front, as render.h's meshes
  } else {
    glDisable(GL_CULL_FACE);
  }
  glUseProgram(s.terrainProgram);
  s.terrainDeform.set(v);
  const double ambient = std::clamp(shading.ambient, 0.0, 1.0);
  glUniform3f(s.tSun, static_cast<float>(shading.sunDirection[0]), static_cast<float>(shading.sunDirection[1]),
              static_cast<float>(shading.sunDirection[2]));
  glUniform1f(s.tAmbient, static_cast<float>(ambient));
  glUniform1i(s.tTexture, kTextureUnit);
  glUniform3ui(s.tBaseColor, shading.baseColor[0], shading.baseColor[1], shading.baseColor[2]);
  auto drawMeshes = [&](std::span<const GlMesh> meshes, const Culling& culling) {
    for (const GlMesh& mesh : meshes) {
      const MeshEntry* e = s.meshFor(mesh, errors);
      if (e == nullptr) return false;
      if (e->indexCount == 0) continue;
      glUniform1i(s.tShaded, e->hasNormals && ambient < 1 ? 1 : 0);
      glUniform1i(s.tTextured, e->textured ? 1 : 0);
      glUniform2i(s.tTextureSize, e->textureWidth, e->textureHeight);
      glActiveTexture(GL_TEXTURE0 + kTextureUnit);
      glBindTexture(GL_TEXTURE_2D, e->texture);
      glBindVertexArray(e->vao);
      // Consecutive runs on screen go in one call; triangles keep their order (ties: the first drawn).
      std::size_t first = 0, count = 0;
      auto flush = [&] {
        if (count > 0)
          glDrawElements(GL_TRIANGLES, static_cast<GLsizei>(count), GL_UNSIGNED_INT,
                         reinterpret_cast<const void*>(first * sizeof(std::uint32_t)));
        count = 0;
      };
      for (const Run& run : e->runs) {
        if (culling.culled(run)) {
          flush();
          continue;
        }
        if (count == 0) first = run.firstIndex;
        count += run.indexCount;
      }
      flush();
    }
    return true;
  };
  // The distant layer first, with its own depth range and no field; then the depth (and its
  // bits for the read-back) cleared for the frame's own meshes.
  if (scene.distantCamera != nullptr && !scene.distantMeshes.empty() && scene.distantCamera->width == camera.width &&
      scene.distantCamera->height == camera.height) {
    const auto distant = packDeformation(*scene.distantCamera, nullptr);
    if (!distant.ok()) {
      errors.merge(distant.errors);
      return fail();
    }
    s.terrainDeform.set(*distant.value);
    if (!drawMeshes(scene.distantMeshes, Culling(*scene.distantCamera, *distant.value, nullptr))) return fail();
    glClearBufferuiv(GL_COLOR, 1, farBits);
    glClearBufferfv(GL_DEPTH, 0, &far);
    s.terrainDeform.set(v);
  }
  const Culling culling(camera, v, deformation);
  if (!drawMeshes(scene.meshes, culling)) return fail();
  glBindVertexArray(0);

  // 2. Lines, over the terrain's colour, tested against its depth.
  glBindFramebuffer(GL_FRAMEBUFFER, s.lineFbo);
  glDisable(GL_DEPTH_TEST);
  glDepthMask(GL_FALSE);
  glDisable(GL_CULL_FACE);
  s.buildSegments(scene, culling);
  if (!s.segments.empty()) {
    glUseProgram(s.lineProgram);
    s.lineDeform.set(v);
    glUniform2f(s.lViewport, v.viewport[0], v.viewport[1]);
    glUniformMatrix4fv(s.lProjection, 1, GL_FALSE, v.projection.data());
    glUniform1i(s.lAffine, v.affineProjection ? 1 : 0);
    glUniform1i(s.lDepthBits, kDepthUnit);
    glActiveTexture(GL_TEXTURE0 + kDepthUnit);
    glBindTexture(GL_TEXTURE_2D, s.depthBits);
    glBindVertexArray(s.lineVao);
    glBindBuffer(GL_ARRAY_BUFFER, s.lineBuffer);
    const std::size_t bytes = s.segments.size() * sizeof(Segment);
    if (bytes > s.lineCapacity) s.lineCapacity = std::max(bytes, 2 * s.lineCapacity);
    glBufferData(GL_ARRAY_BUFFER, static_cast<GLsizeiptr>(s.lineCapacity), nullptr, GL_STREAM_DRAW);
    glBufferSubData(GL_ARRAY_BUFFER, 0, static_cast<GLsizeiptr>(bytes), s.segments.data());
    glDrawArraysInstanced(GL_TRIANGLE_STRIP, 0, 4, static_cast<GLsizei>(s.segments.size()));
    glBindVertexArray(0);
  }

  // 3. The car, on top (render.h: drawCar).
  const Enu& car = scene.car;
  if (scene.drawCar && std::isfinite(car.e) && std::isfinite(car.n) && std::isfinite(car.u) &&
      std::isfinite(scene.carHeadingRad)) {
    const auto corners = carWedgeCorners(Enu{0, 0, 0}, scene.carHeadingRad);
    float offsets[6];
    for (std::size_t k = 0; k < 3; ++k) {
      offsets[2 * k] = static_cast<float>(corners[k].e);
      offsets[2 * k + 1] = static_cast<float>(corners[k].n);
    }
    glUseProgram(s.carProgram);
    s.carDeform.set(v);
    glUniform3f(s.cCar, static_cast<float>(car.e), static_cast<float>(car.n), static_cast<float>(car.u));
    glUniform4ui(s.cColor, kCarColor[0], kCarColor[1], kCarColor[2], 255);
    glBindVertexArray(s.carVao);
    glBindBuffer(GL_ARRAY_BUFFER, s.carBuffer);
    glBufferSubData(GL_ARRAY_BUFFER, 0, sizeof offsets, offsets);
    glDrawArrays(GL_TRIANGLES, 0, 3);
    glBindVertexArray(0);
  }

  s.timings.drawMs = msSince(t) - s.timings.uploadMs;
  t = Clock::now();
  s.readBack(readback, out);
  s.timings.readbackMs = msSince(t);
  s.evictOverBudget();
  if (!checkGl(errors, "drawing the frame")) return fail();
  return errors;
}

ErrorList GlRenderer::clipPositions(const CameraView& camera, const ViewDeformation* deformation,
                                    std::span<const float> xyz, std::vector<float>& clip) {
  State& s = *state_;
  ErrorList errors;
  clip.clear();
  if (xyz.size() % 3 != 0) {
    errors.addError("gl: clipPositions needs 3 floats per vertex, got " + std::to_string(xyz.size()));
    return errors;
  }
  std::string error;
  if (!s.egl->makeCurrent(error)) {
    errors.addError("gl: " + error);
    return errors;
  }
  const auto packed = packDeformation(camera, deformation);
  if (!packed.ok()) return packed.errors;
  while (glGetError() != GL_NO_ERROR) {
    // not ours (see draw)
  }
  const std::size_t nv = xyz.size() / 3;
  if (nv == 0) return errors;
  if (s.feedbackVao == 0) {
    glGenVertexArrays(1, &s.feedbackVao);
    glGenBuffers(1, &s.feedbackInput);
    glGenBuffers(1, &s.feedbackOutput);
  }
  // Nothing is rasterised, but a draw call still needs a complete framebuffer (surfaceless EGL
  // has no default one).
  errors.merge(s.ensureTarget(camera.width, camera.height));
  if (errors.hasErrors()) return errors;
  glBindFramebuffer(GL_FRAMEBUFFER, s.terrainFbo);
  s.uploadField(*packed.value);
  glBindVertexArray(s.feedbackVao);
  glBindBuffer(GL_ARRAY_BUFFER, s.feedbackInput);
  glBufferData(GL_ARRAY_BUFFER, static_cast<GLsizeiptr>(xyz.size() * sizeof(float)), xyz.data(), GL_STREAM_DRAW);
  glEnableVertexAttribArray(kPosition);
  glVertexAttribPointer(kPosition, 3, GL_FLOAT, GL_FALSE, 0, nullptr);
  glDisableVertexAttribArray(kNormal);
  glDisableVertexAttribArray(kTexcoord);
  glVertexAttrib3f(kNormal, 0, 0, 1);
  glVertexAttrib2f(kTexcoord, 0, 0);
  const auto bytes = static_cast<GLsizeiptr>(nv * 4 * sizeof(float));
  glBindBuffer(GL_TRANSFORM_FEEDBACK_BUFFER, s.feedbackOutput);
  glBufferData(GL_TRANSFORM_FEEDBACK_BUFFER, bytes, nullptr, GL_STREAM_READ);
  glBindBufferBase(GL_TRANSFORM_FEEDBACK_BUFFER, 0, s.feedbackOutput);
  glUseProgram(s.terrainProgram);
  s.terrainDeform.set(*packed.value);
  glEnable(GL_RASTERIZER_DISCARD);
  glBeginTransformFeedback(GL_POINTS);
  glDrawArrays(GL_POINTS, 0, static_cast<GLsizei>(nv));
  glEndTransformFeedback();
  glDisable(GL_RASTERIZER_DISCARD);
  glBindBufferBase(GL_TRANSFORM_FEEDBACK_BUFFER, 0, 0);
  glBindBuffer(GL_TRANSFORM_FEEDBACK_BUFFER, s.feedbackOutput);
  const void* mapped = glMapBufferRange(GL_TRANSFORM_FEEDBACK_BUFFER, 0, bytes, GL_MAP_READ_BIT);
  if (mapped != nullptr) {
    clip.resize(nv * 4);
    std::memcpy(clip.data(), mapped, static_cast<std::size_t>(bytes));
    glUnmapBuffer(GL_TRANSFORM_FEEDBACK_BUFFER);
  }
  glBindBuffer(GL_TRANSFORM_FEEDBACK_BUFFER, 0);
  glBindVertexArray(0);
  if (!checkGl(errors, "transform feedback") || mapped == nullptr) {
    if (!errors.hasErrors()) errors.addError("gl: transform feedback: the output buffer could not be mapped");
    clip.clear();
  }
  return errors;
}

}  // namespace clearroute
