// Writes a small sample scene with glb_write.h (a textured bumpy terrain patch, a red line and a
// perspective camera) for the Khronos validator test: glb_write_sample OUT_DIR.
#include <clearroute/glb_write.h>
#include <clearroute/render.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <iterator>

int main(int argc, char** argv) {
  using namespace clearroute;
  if (argc != 2) {
    std::fprintf(stderr, "usage: glb_write_sample OUT_DIR\n");
    return 2;
  }
  const std::filesystem::path dir = argv[1];
  std::filesystem::create_directories(dir);
  constexpr int kN = 17;  // vertices per side, 50 m apart, a Gaussian hill 300 m high
  std::vector<float> pos, nrm, uv;
  auto h = [](double e, double n) { return 300 * std::exp(-((e - 400) * (e - 400) + (n - 400) * (n - 400)) / 60000); };
  for (int r = 0; r < kN; ++r)
    for (int c = 0; c < kN; ++c) {
      const double e = 50.0 * c, n = 50.0 * r;
      const double de = (h(e + 1, n) - h(e - 1, n)) / 2, dn = (h(e, n + 1) - h(e, n - 1)) / 2;
      const double len = std::sqrt(de * de + dn * dn + 1);
      pos.insert(pos.end(), {float(e), float(n), float(h(e, n))});
      nrm.insert(nrm.end(), {float(-de / len), float(-dn / len), float(1 / len)});
      uv.insert(uv.end(), {float(c) / (kN - 1), 1 - float(r) / (kN - 1)});
    }
  std::vector<std::uint32_t> idx;
  for (std::uint32_t r = 0; r + 1 < kN; ++r)
    for (std::uint32_t c = 0; c + 1 < kN; ++c) {
      const std::uint32_t a = r * kN + c;
      idx.insert(idx.end(), {a, a + 1, a + kN + 1, a, a + kN + 1, a + kN});
    }
  Image texture{4, 4, std::vector<std::uint8_t>(48, 0)};
  for (int i = 0; i < 16; ++i) texture.rgb[static_cast<std::size_t>(3 * i + 1)] = static_cast<std::uint8_t>(60 + 12 * i);
  const auto pngPath = dir / "sample_texture.png";
  if (!writePng(pngPath.string(), texture)) return 1;
  std::ifstream in(pngPath, std::ios::binary);
  const std::vector<std::uint8_t> png((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  std::filesystem::remove(pngPath);

  GlbScene scene;
  scene.meshes.push_back({"terrain", pos, nrm, uv, idx, png, {}, true});
  std::vector<Enu> route;
  for (int k = 0; k <= 16; ++k) route.push_back({50.0 * k, 400, h(50.0 * k, 400) + 2});
  scene.lines.push_back({"route", {route}, {0.86f, 0.08f, 0.08f, 1}});
  CameraView view;
  view.view = lookAt(Enu{-600, -800, 900}, Enu{400, 400, 100}, Enu{0, 0, 1});
  view.projection = perspective(45, 640.0 / 480.0, 10, 10000);
  scene.camera = view;
  const ErrorList errors = writeSceneGlb(dir / "sample.glb", scene);
  if (errors.hasErrors()) {
    std::fprintf(stderr, "glb_write_sample: %s\n", errors.joinedErrors().c_str());
    return 1;
  }
  return 0;
}
