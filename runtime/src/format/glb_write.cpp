// Uncompressed glTF 2.0 scenes (glTF 2.0 specification: 3.6 buffers and accessors, 3.10 cameras,
// 3.7.2.1 mesh primitive attributes; KHR_materials_unlit). See glb_write.h for the frames.
#include <clearroute/glb.h>
#include <clearroute/glb_write.h>

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <fstream>
#include <limits>
#include <system_error>

namespace clearroute {
namespace {

using nlohmann::json;

// glTF enumerations (specification 5.1.x).
constexpr int kFloat = 5126;
constexpr int kUnsignedInt = 5125;
constexpr int kArrayBuffer = 34962;
constexpr int kElementArrayBuffer = 34963;
constexpr int kModeLines = 1;
constexpr int kModeTriangles = 4;
constexpr int kLinear = 9729;
constexpr int kLinearMipmapLinear = 9987;
constexpr int kClampToEdge = 33071;

// ENU (e, n, u) -> glTF (x, y, z) = (e, u, -n), as the tile format.
std::array<float, 3> toGltf(double e, double n, double u) {
  return {static_cast<float>(e), static_cast<float>(u), static_cast<float>(-n)};
}

// The single BIN chunk, built up view by view. Every view starts on a 4-byte boundary, which
// satisfies the alignment of every component type written here.
class BinBuilder {
 public:
  explicit BinBuilder(json& root) : root_(root) {}

  int addView(const void* data, std::size_t bytes, int target) {
    while (bin_.size() % 4 != 0) bin_.push_back(0);
    json view = {{"buffer", 0}, {"byteOffset", bin_.size()}, {"byteLength", bytes}};
    if (target != 0) view["target"] = target;
    const auto* p = static_cast<const std::uint8_t*>(data);
    bin_.insert(bin_.end(), p, p + bytes);
    root_["bufferViews"].push_back(view);
    return static_cast<int>(root_["bufferViews"].size()) - 1;
  }

  int addAccessor(const void* data, std::size_t count, int componentType, const char* type, int components,
                  int target, const json& min = nullptr, const json& max = nullptr) {
    const int view = addView(data, count * components * 4, target);
    json a = {{"bufferView", view}, {"componentType", componentType}, {"count", count}, {"type", type}};
    if (!min.is_null()) a["min"] = min;
    if (!max.is_null()) a["max"] = max;
    root_["accessors"].push_back(a);
    return static_cast<int>(root_["accessors"].size()) - 1;
  }

  std::vector<std::uint8_t>& bytes() { return bin_; }

 private:
  json& root_;
  std::vector<std::uint8_t> bin_;
};

// POSITION accessor (min/max are required by the specification) from glTF-frame floats.
int addPositions(BinBuilder& bin, const std::vector<float>& xyz) {
  std::array<float, 3> lo{}, hi{};
  lo.fill(std::numeric_limits<float>::max());
  hi.fill(std::numeric_limits<float>::lowest());
  for (std::size_t i = 0; i < xyz.size(); ++i) {
    lo[i % 3] = std::min(lo[i % 3], xyz[i]);
    hi[i % 3] = std::max(hi[i % 3], xyz[i]);
  }
  return bin.addAccessor(xyz.data(), xyz.size() / 3, kFloat, "VEC3", 3, kArrayBuffer, lo, hi);
}

json colorJson(const std::array<float, 4>& c) { return {c[0], c[1], c[2], c[3]}; }

bool allFinite(std::span<const float> v) {
  return std::all_of(v.begin(), v.end(), [](float x) { return std::isfinite(x); });
}

ErrorList checkMesh(const GlbMeshInput& m) {
  ErrorList e;
  const std::string who = "mesh '" + m.name + "': ";
  const std::size_t n = m.positions.size() / 3;
  if (m.positions.size() % 3 != 0 || n == 0) e.addError(who + "positions are not a non-empty list of xyz triples");
  if (!allFinite(m.positions)) e.addError(who + "non-finite position");
  if (!m.normals.empty() && m.normals.size() != 3 * n) e.addError(who + "normals do not match the positions");
  if (!m.texcoords.empty() && m.texcoords.size() != 2 * n) e.addError(who + "texcoords do not match the positions");
  if (!m.texturePng.empty() && m.texcoords.empty()) e.addError(who + "a texture needs texcoords");
  if (m.indices.empty() || m.indices.size() % 3 != 0) e.addError(who + "indices are not a non-empty list of triangles");
  if (std::any_of(m.indices.begin(), m.indices.end(), [&](std::uint32_t i) { return i >= n; }))
    e.addError(who + "index out of range");
  return e;
}

}  // namespace

Result<GlbCameraParameters> cameraParameters(const Mat4& p) {
  using R = Result<GlbCameraParameters>;
  if (!std::all_of(p.begin(), p.end(), [](double v) { return std::isfinite(v); }))
    return R::failure("camera: non-finite projection matrix");
  // Every off-diagonal term except the depth row/column must vanish for a symmetric frustum.
  for (int k : {1, 2, 3, 4, 6, 7, 8, 9, 12, 13})
    if (p[k] != 0) return R::failure("camera: the projection is off-centre or skewed (glTF cannot store it)");
  GlbCameraParameters c;
  if (p[11] == 0) {
    // glOrtho: p[0] = 1/xmag, p[5] = 1/ymag, p[10] = -2/(f-n), p[14] = -(f+n)/(f-n), p[15] = 1.
    if (p[15] != 1 || p[0] <= 0 || p[5] <= 0 || p[10] >= 0) return R::failure("camera: not an orthographic projection");
    c.orthographic = true;
    c.xmag = 1 / p[0];
    c.ymag = 1 / p[5];
    c.znear = (p[14] + 1) / p[10];
    c.zfar = (p[14] - 1) / p[10];
  } else {
    // gluPerspective: p[0] = f/aspect, p[5] = f = 1/tan(yfov/2), p[10] = (F+N)/(N-F),
    // p[14] = 2FN/(N-F), p[11] = -1, p[15] = 0.
    if (p[11] != -1 || p[15] != 0 || p[0] <= 0 || p[5] <= 0) return R::failure("camera: not a perspective projection");
    c.yfovRad = 2 * std::atan(1 / p[5]);
    c.aspectRatio = p[5] / p[0];
    c.znear = p[14] / (p[10] - 1);
    c.zfar = p[14] / (p[10] + 1);
  }
  if (!(c.znear > 0 && c.zfar > c.znear && std::isfinite(c.zfar)))
    return R::failure("camera: clip distances are not 0 < znear < zfar");
  R r;
  r.value = c;
  return r;
}

Mat4 cameraNodeMatrix(const Mat4& v) {
  // view = [R t; 0 1] (rigid), so inverse(view) = [R^T, -R^T t]. Then left-multiply by C, which
  // maps ENU rows (e, n, u) to glTF rows (e, u, -n).
  double inv[3][4];  // rows of the 3x4 part of inverse(view)
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) inv[r][c] = v[r * 4 + c];  // (R^T)(r, c) = R(c, r) = v[r * 4 + c]
    inv[r][3] = -(inv[r][0] * v[12] + inv[r][1] * v[13] + inv[r][2] * v[14]);
  }
  const double rows[3][4] = {{inv[0][0], inv[0][1], inv[0][2], inv[0][3]},
                             {inv[2][0], inv[2][1], inv[2][2], inv[2][3]},
                             {-inv[1][0], -inv[1][1], -inv[1][2], -inv[1][3]}};
  Mat4 m{};
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 4; ++c) m[c * 4 + r] = rows[r][c];
  m[15] = 1;
  return m;
}

Result<std::vector<std::uint8_t>> composeSceneGlb(const GlbScene& scene) {
  using R = Result<std::vector<std::uint8_t>>;
  ErrorList errors;
  for (const auto& m : scene.meshes) errors.merge(checkMesh(m));
  for (const auto& l : scene.lines)
    for (const auto& line : l.polylines)
      for (const Enu& p : line)
        if (!std::isfinite(p.e) || !std::isfinite(p.n) || !std::isfinite(p.u))
          errors.addError("lines '" + l.name + "': non-finite point");
  std::optional<GlbCameraParameters> camera;
  if (scene.camera) {
    auto c = cameraParameters(scene.camera->projection);
    if (!c.ok()) errors.merge(c.errors);
    else camera = *c.value;
  }
  if (scene.meshes.empty() && scene.lines.empty()) errors.addError("GLB scene: nothing to write");
  if (errors.hasErrors()) {
    R r;
    r.errors = errors;
    return r;
  }

  json root = {{"asset", {{"version", "2.0"}, {"generator", "clearroute glb_writer"}}},
               {"scene", 0},
               {"scenes", json::array({json::object({{"nodes", json::array()}})})},
               {"nodes", json::array()},
               {"meshes", json::array()},
               {"materials", json::array()},
               {"accessors", json::array()},
               {"bufferViews", json::array()}};
  BinBuilder bin(root);
  bool usesUnlit = false;
  auto addNode = [&](json node) {
    root["nodes"].push_back(std::move(node));
    root["scenes"][0]["nodes"].push_back(root["nodes"].size() - 1);
  };

  for (const GlbMeshInput& m : scene.meshes) {
    const std::size_t n = m.positions.size() / 3;
    std::vector<float> xyz(3 * n), nrm;
    for (std::size_t i = 0; i < n; ++i) {
      const auto g = toGltf(m.positions[3 * i], m.positions[3 * i + 1], m.positions[3 * i + 2]);
      std::copy(g.begin(), g.end(), xyz.begin() + static_cast<std::ptrdiff_t>(3 * i));
    }
    json attributes = {{"POSITION", addPositions(bin, xyz)}};
    if (!m.normals.empty()) {
      nrm.resize(3 * n);
      for (std::size_t i = 0; i < n; ++i) {
        // Renormalised in float: the validator rejects normals that are not unit to 5e-4, and
        // a bilinear or averaged normal may be slightly off.
        const double e = m.normals[3 * i], no = m.normals[3 * i + 1], u = m.normals[3 * i + 2];
        const double len = std::sqrt(e * e + no * no + u * u);
        const auto g = len > 0 ? toGltf(e / len, no / len, u / len) : toGltf(0, 0, 1);
        std::copy(g.begin(), g.end(), nrm.begin() + static_cast<std::ptrdiff_t>(3 * i));
      }
      attributes["NORMAL"] = bin.addAccessor(nrm.data(), n, kFloat, "VEC3", 3, kArrayBuffer);
    }
    if (!m.texcoords.empty())
      attributes["TEXCOORD_0"] = bin.addAccessor(m.texcoords.data(), n, kFloat, "VEC2", 2, kArrayBuffer);
    const int indices = bin.addAccessor(m.indices.data(), m.indices.size(), kUnsignedInt, "SCALAR", 1,
                                        kElementArrayBuffer);

    json pbr = {{"metallicFactor", 0.0}, {"roughnessFactor", 1.0}};
    if (!m.texturePng.empty()) {
      if (!root.contains("samplers"))
        root["samplers"] = json::array({json::object({{"magFilter", kLinear},
                                                      {"minFilter", kLinearMipmapLinear},
                                                      {"wrapS", kClampToEdge},
                                                      {"wrapT", kClampToEdge}})});
      const int view = bin.addView(m.texturePng.data(), m.texturePng.size(), 0);
      root["images"].push_back({{"bufferView", view}, {"mimeType", "image/png"}});
      root["textures"].push_back({{"sampler", 0}, {"source", root["images"].size() - 1}});
      pbr["baseColorTexture"] = {{"index", root["textures"].size() - 1}};
    } else {
      pbr["baseColorFactor"] = colorJson(m.baseColor);
    }
    json material = {{"name", m.name}, {"pbrMetallicRoughness", pbr}};
    if (m.unlit) {
      material["extensions"] = {{"KHR_materials_unlit", json::object()}};
      usesUnlit = true;
    }
    root["materials"].push_back(material);
    root["meshes"].push_back(
        {{"name", m.name},
         {"primitives",
          json::array({{{"attributes", attributes},
                        {"indices", indices},
                        {"material", root["materials"].size() - 1},
                        {"mode", kModeTriangles}}})}});
    addNode({{"name", m.name}, {"mesh", root["meshes"].size() - 1}});
  }

  for (const GlbLinesInput& l : scene.lines) {
    std::vector<float> xyz;
    std::vector<std::uint32_t> idx;
    for (const auto& line : l.polylines) {
      if (line.size() < 2) continue;
      const auto first = static_cast<std::uint32_t>(xyz.size() / 3);
      for (const Enu& p : line) {
        const auto g = toGltf(p.e, p.n, p.u);
        xyz.insert(xyz.end(), g.begin(), g.end());
      }
      for (std::uint32_t k = 0; k + 1 < line.size(); ++k) {
        idx.push_back(first + k);
        idx.push_back(first + k + 1);
      }
    }
    if (idx.empty()) continue;  // nothing drawable; an empty accessor would be invalid glTF
    const int positions = addPositions(bin, xyz);
    const int indices = bin.addAccessor(idx.data(), idx.size(), kUnsignedInt, "SCALAR", 1, kElementArrayBuffer);
    // Lines have no normals, so they are unlit: the colour shows as given in every viewer.
    root["materials"].push_back({{"name", l.name},
                                 {"pbrMetallicRoughness", {{"baseColorFactor", colorJson(l.color)},
                                                           {"metallicFactor", 0.0}, {"roughnessFactor", 1.0}}},
                                 {"extensions", {{"KHR_materials_unlit", json::object()}}}});
    usesUnlit = true;
    root["meshes"].push_back({{"name", l.name},
                              {"primitives", json::array({{{"attributes", {{"POSITION", positions}}},
                                                           {"indices", indices},
                                                           {"material", root["materials"].size() - 1},
                                                           {"mode", kModeLines}}})}});
    addNode({{"name", l.name}, {"mesh", root["meshes"].size() - 1}});
  }

  if (camera) {
    json c = {{"name", scene.cameraName}};
    if (camera->orthographic) {
      c["type"] = "orthographic";
      c["orthographic"] = {{"xmag", camera->xmag}, {"ymag", camera->ymag}, {"znear", camera->znear}, {"zfar", camera->zfar}};
    } else {
      c["type"] = "perspective";
      c["perspective"] = {{"yfov", camera->yfovRad}, {"aspectRatio", camera->aspectRatio},
                          {"znear", camera->znear}, {"zfar", camera->zfar}};
    }
    root["cameras"] = json::array({c});
    const Mat4 m = cameraNodeMatrix(scene.camera->view);
    addNode({{"name", scene.cameraName}, {"camera", 0}, {"matrix", std::vector<double>(m.begin(), m.end())}});
  }

  if (usesUnlit) root["extensionsUsed"] = json::array({"KHR_materials_unlit"});
  if (root["meshes"].empty()) root.erase("meshes");
  if (root["materials"].empty()) root.erase("materials");
  std::vector<std::uint8_t>& bytes = bin.bytes();
  if (bytes.empty()) {
    root.erase("accessors");
    root.erase("bufferViews");
  } else {
    root["buffers"] = json::array({json::object({{"byteLength", bytes.size()}})});
  }
  R r;
  r.value = composeGlb(root.dump(), bytes);
  return r;
}

ErrorList writeSceneGlb(const std::filesystem::path& path, const GlbScene& scene) {
  auto glb = composeSceneGlb(scene);
  if (!glb.ok()) return glb.errors;
  ErrorList errors;
  // The temporary lives beside the target, so the rename stays within one file system (atomic).
  std::filesystem::path temp = path;
  temp += ".partial";
  {
    std::ofstream out(temp, std::ios::binary | std::ios::trunc);
    out.write(reinterpret_cast<const char*>(glb.value->data()), static_cast<std::streamsize>(glb.value->size()));
    out.close();
    if (!out) {
      std::error_code ignored;
      std::filesystem::remove(temp, ignored);
      errors.addError(path.string() + ": cannot write the GLB file");
      return errors;
    }
  }
  std::error_code ec;
  std::filesystem::rename(temp, path, ec);
  if (ec) {
    std::error_code ignored;
    std::filesystem::remove(temp, ignored);
    errors.addError(path.string() + ": cannot move the GLB into place: " + ec.message());
  }
  return errors;
}

}  // namespace clearroute
