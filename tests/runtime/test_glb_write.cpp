// glb_write.h: scenes written as uncompressed GLB and read back with an independent reader
// (tinygltf), checking positions in glTF's y-up frame, the lines, the texture and the camera.
#include <clearroute/glb.h>
#include <clearroute/glb_write.h>
#include <clearroute/render.h>

#include <tiny_gltf.h>

#include "test_support.h"

#include <cmath>
#include <cstring>
#include <numbers>

namespace clearroute {
namespace {

// A 3 x 3 grid, 100 m spacing, heights h = 10 * col + row (ENU), normals up, uv across the grid.
struct SmallGrid {
  std::vector<float> positions, normals, texcoords;
  std::vector<std::uint32_t> indices;
  SmallGrid() {
    for (float r = 0; r < 3; ++r)
      for (float c = 0; c < 3; ++c) {
        positions.insert(positions.end(), {100.0f * c, 100.0f * r, 10.0f * c + r});
        normals.insert(normals.end(), {0, 0, 1});
        texcoords.insert(texcoords.end(), {0.5f * c, 1 - 0.5f * r});
      }
    for (std::uint32_t r = 0; r < 2; ++r)
      for (std::uint32_t c = 0; c < 2; ++c) {
        const std::uint32_t a = r * 3 + c;
        indices.insert(indices.end(), {a, a + 1, a + 4, a, a + 4, a + 3});
      }
  }
};

std::vector<std::uint8_t> tinyPng() {
  Image image{2, 2, {255, 0, 0, 0, 255, 0, 0, 0, 255, 255, 255, 255}};
  const auto path = test::scratchDir("glb_write_png") / "t.png";
  EXPECT_TRUE(writePng(path.string(), image));
  return test::readBytes(path);
}

tinygltf::Model load(const std::filesystem::path& path) {
  tinygltf::TinyGLTF loader;
  // Built without stb_image: keep the image bytes undecoded.
  loader.SetImageLoader([](tinygltf::Image*, const int, std::string*, std::string*, int, int, const unsigned char*,
                           int, void*) { return true; },
                        nullptr);
  tinygltf::Model model;
  std::string err, warn;
  EXPECT_TRUE(loader.LoadBinaryFromFile(&model, &err, &warn, path.string())) << err << warn;
  return model;
}

std::vector<float> floats(const tinygltf::Model& m, int accessor) {
  const auto& a = m.accessors.at(static_cast<std::size_t>(accessor));
  const auto& v = m.bufferViews.at(static_cast<std::size_t>(a.bufferView));
  const auto& b = m.buffers.at(static_cast<std::size_t>(v.buffer));
  EXPECT_EQ(a.componentType, TINYGLTF_COMPONENT_TYPE_FLOAT);
  const std::size_t n = a.count * static_cast<std::size_t>(tinygltf::GetNumComponentsInType(a.type));
  std::vector<float> out(n);
  std::memcpy(out.data(), b.data.data() + v.byteOffset + a.byteOffset, n * 4);
  return out;
}

// The pixel of a glTF world point through a glTF camera node, from the glTF specification's
// projection matrices (3.10.3), independently of glb_writer's decoding.
std::array<double, 2> gltfPixel(const tinygltf::Model& model, const std::array<double, 3>& gltfWorld, int width,
                                int height) {
  const tinygltf::Node* node = nullptr;
  for (const auto& n : model.nodes)
    if (n.camera >= 0) node = &n;
  EXPECT_NE(node, nullptr);
  EXPECT_EQ(node->matrix.size(), 16u);
  const auto& M = node->matrix;  // camera -> world, column-major, rigid
  // eye = R^T (p - t)
  double d[3], eye[3];
  for (int k = 0; k < 3; ++k) d[k] = gltfWorld[static_cast<std::size_t>(k)] - M[12 + static_cast<std::size_t>(k)];
  for (int c = 0; c < 3; ++c) {
    eye[c] = 0;
    for (int r = 0; r < 3; ++r) eye[c] += M[static_cast<std::size_t>(c * 4 + r)] * d[r];
  }
  const auto& cam = model.cameras.at(static_cast<std::size_t>(node->camera));
  double ndcX = 0, ndcY = 0;
  if (cam.type == "perspective") {
    const double t = std::tan(cam.perspective.yfov / 2);
    ndcX = eye[0] / (cam.perspective.aspectRatio * t) / -eye[2];
    ndcY = eye[1] / t / -eye[2];
  } else {
    ndcX = eye[0] / cam.orthographic.xmag;
    ndcY = eye[1] / cam.orthographic.ymag;
  }
  return {(ndcX + 1) / 2 * width, (1 - ndcY) / 2 * height};
}

TEST(GlbWrite, MeshLinesAndPerspectiveCameraReadBackWithTinygltf) {
  const SmallGrid g;
  const auto png = tinyPng();
  GlbScene scene;
  scene.meshes.push_back({"terrain", g.positions, g.normals, g.texcoords, g.indices, png, {}, true});
  scene.lines.push_back({"route", {{{0, 0, 5}, {100, 100, 20}, {200, 200, 30}}, {{0, 200, 1}}}, {1, 0, 0, 1}});
  CameraView view;
  view.width = 640;
  view.height = 480;
  view.view = lookAt(Enu{-300, -400, 500}, Enu{100, 100, 0}, Enu{0, 0, 1});
  view.projection = perspective(45, 640.0 / 480.0, 10, 5000);
  scene.camera = view;
  const auto path = test::scratchDir("glb_write") / "scene.glb";
  const ErrorList errors = writeSceneGlb(path, scene);
  ASSERT_FALSE(errors.hasErrors()) << errors.joinedErrors();
  EXPECT_FALSE(std::filesystem::exists(path.string() + ".partial"));

  const tinygltf::Model model = load(path);
  ASSERT_EQ(model.meshes.size(), 2u);
  const auto& tri = model.meshes[0].primitives.at(0);
  EXPECT_EQ(tri.mode, TINYGLTF_MODE_TRIANGLES);
  const auto pos = floats(model, tri.attributes.at("POSITION"));
  ASSERT_EQ(pos.size(), g.positions.size());
  for (std::size_t i = 0; i < 9; ++i) {  // glTF (x, y, z) = (east, up, -north)
    EXPECT_EQ(pos[3 * i], g.positions[3 * i]);
    EXPECT_EQ(pos[3 * i + 1], g.positions[3 * i + 2]);
    EXPECT_EQ(pos[3 * i + 2], -g.positions[3 * i + 1]);
  }
  const auto& posAccessor = model.accessors.at(static_cast<std::size_t>(tri.attributes.at("POSITION")));
  EXPECT_EQ(posAccessor.minValues, (std::vector<double>{0, 0, -200}));
  EXPECT_EQ(posAccessor.maxValues, (std::vector<double>{200, 22, 0}));
  const auto nrm = floats(model, tri.attributes.at("NORMAL"));
  EXPECT_EQ(nrm[1], 1.0f);  // up is glTF +y
  EXPECT_EQ(floats(model, tri.attributes.at("TEXCOORD_0")), g.texcoords);
  EXPECT_EQ(model.accessors.at(static_cast<std::size_t>(tri.indices)).count, g.indices.size());
  ASSERT_EQ(model.images.size(), 1u);
  EXPECT_EQ(model.images[0].mimeType, "image/png");
  const auto& mat = model.materials.at(static_cast<std::size_t>(tri.material));
  EXPECT_EQ(mat.pbrMetallicRoughness.baseColorTexture.index, 0);
  EXPECT_TRUE(mat.extensions.count("KHR_materials_unlit"));

  const auto& line = model.meshes[1].primitives.at(0);
  EXPECT_EQ(line.mode, TINYGLTF_MODE_LINE);
  EXPECT_EQ(model.accessors.at(static_cast<std::size_t>(line.indices)).count, 4u);  // the 1-point line is skipped
  EXPECT_EQ(floats(model, line.attributes.at("POSITION")),
            (std::vector<float>{0, 5, 0, 100, 20, -100, 200, 30, -200}));
  EXPECT_EQ(model.materials.at(static_cast<std::size_t>(line.material)).pbrMetallicRoughness.baseColorFactor,
            (std::vector<double>{1, 0, 0, 1}));

  ASSERT_EQ(model.cameras.size(), 1u);
  EXPECT_EQ(model.cameras[0].type, "perspective");
  EXPECT_NEAR(model.cameras[0].perspective.yfov, 45 * std::numbers::pi / 180, 1e-12);
  EXPECT_NEAR(model.cameras[0].perspective.aspectRatio, 640.0 / 480.0, 1e-12);
  EXPECT_NEAR(model.cameras[0].perspective.znear, 10, 1e-9);
  EXPECT_NEAR(model.cameras[0].perspective.zfar, 5000, 1e-6);
  for (const Enu p : {Enu{100, 100, 0}, Enu{250, -30, 80}, Enu{-120, 300, 15}}) {
    const ScreenPoint s = projectToScreen(view, p);
    ASSERT_TRUE(s.inFront);
    const auto q = gltfPixel(model, {p.e, p.u, -p.n}, view.width, view.height);
    EXPECT_NEAR(q[0], s.x, 1e-6);
    EXPECT_NEAR(q[1], s.y, 1e-6);
  }
}

TEST(GlbWrite, OrthographicCameraKeepsItsPixels) {
  const SmallGrid g;
  GlbScene scene;
  scene.meshes.push_back({"terrain", g.positions, g.normals, {}, g.indices, {}, {0.5f, 0.5f, 0.5f, 1}, false});
  CameraView view;
  view.width = 400;
  view.height = 300;
  view.view = lookAt(Enu{100, -2000, 3000}, Enu{100, 100, 0}, Enu{0, 0, 1});
  const double xmag = 800, ymag = 600, n = 100, f = 9000;  // glOrtho(-xmag, xmag, -ymag, ymag, n, f)
  view.projection = {1 / xmag, 0, 0, 0, 0, 1 / ymag, 0, 0, 0, 0, -2 / (f - n), 0, 0, 0, -(f + n) / (f - n), 1};
  scene.camera = view;
  const auto path = test::scratchDir("glb_write_ortho") / "ortho.glb";
  ASSERT_FALSE(writeSceneGlb(path, scene).hasErrors());
  const tinygltf::Model model = load(path);
  ASSERT_EQ(model.cameras.size(), 1u);
  EXPECT_EQ(model.cameras[0].type, "orthographic");
  EXPECT_NEAR(model.cameras[0].orthographic.xmag, xmag, 1e-9);
  EXPECT_NEAR(model.cameras[0].orthographic.znear, n, 1e-9);
  EXPECT_NEAR(model.cameras[0].orthographic.zfar, f, 1e-6);
  for (const Enu p : {Enu{100, 100, 0}, Enu{250, -30, 80}}) {
    const ScreenPoint s = projectToScreen(view, p);
    const auto q = gltfPixel(model, {p.e, p.u, -p.n}, view.width, view.height);
    EXPECT_NEAR(q[0], s.x, 1e-6);
    EXPECT_NEAR(q[1], s.y, 1e-6);
  }
}

TEST(GlbWrite, BadInputIsReportedAndNothingWritten) {
  const SmallGrid g;
  std::vector<std::uint32_t> badIndices = {0, 1, 99};
  GlbScene scene;
  scene.meshes.push_back({"broken", g.positions, g.normals, g.texcoords, badIndices, {}, {}, false});
  const auto path = test::scratchDir("glb_write_bad") / "bad.glb";
  const ErrorList errors = writeSceneGlb(path, scene);
  ASSERT_TRUE(errors.hasErrors());
  EXPECT_NE(errors.joinedErrors().find("index out of range"), std::string::npos);
  EXPECT_FALSE(std::filesystem::exists(path));

  EXPECT_TRUE(composeSceneGlb(GlbScene{}).errors.hasErrors());  // empty scene

  GlbScene skewed;
  skewed.meshes.push_back({"t", g.positions, {}, {}, g.indices, {}, {}, false});
  CameraView off;
  off.view = lookAt(Enu{0, 0, 100}, Enu{0, 1, 0}, Enu{0, 0, 1});
  off.projection = perspective(45, 1, 1, 100);
  off.projection[8] = 0.2;  // off-centre frustum: not representable in glTF
  skewed.camera = off;
  EXPECT_TRUE(composeSceneGlb(skewed).errors.hasErrors());

  // Unwritable target: a directory that does not exist.
  GlbScene fine;
  fine.meshes.push_back({"t", g.positions, {}, {}, g.indices, {}, {}, false});
  EXPECT_TRUE(writeSceneGlb(path.parent_path() / "missing" / "x.glb", fine).hasErrors());
}

TEST(GlbWrite, ContainerParsesWithTheRuntimeReader) {
  const SmallGrid g;
  GlbScene scene;
  scene.meshes.push_back({"t", g.positions, {}, {}, g.indices, {}, {}, false});
  const auto bytes = composeSceneGlb(scene);
  ASSERT_TRUE(bytes.ok());
  const auto chunks = parseGlb(*bytes.value);
  ASSERT_TRUE(chunks.ok()) << chunks.errors.joinedErrors();
  EXPECT_EQ(chunks.value->bin.size() % 4, 0u);
  EXPECT_NE(chunks.value->json.find("\"POSITION\""), std::string_view::npos);
}

}  // namespace
}  // namespace clearroute
