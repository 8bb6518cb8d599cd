// One public function of every component of an installed clearroute, linked from outside the
// build: the package's headers, export macros and libraries work together. Also: the shaders the
// installed library embeds are the source tree's files byte for byte.
//   installed_check DEFORM_GLSL EXPECTED_VERSION
#include <clearroute/camera.h>
#include <clearroute/deform.h>
#include <clearroute/deform_shader.h>
#include <clearroute/drive.h>
#include <clearroute/fetch.h>
#include <clearroute/geodesy.h>
#include <clearroute/gl_renderer.h>
#include <clearroute/occlusion_free_view.h>
#include <clearroute/panorama.h>
#include <clearroute/projection.h>
#include <clearroute/render.h>
#include <clearroute/road_class.h>
#include <clearroute/tile.h>
#include <clearroute/tile_cache.h>
#include <clearroute/version.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <string>

using namespace clearroute;

int main(int argc, char** argv) {
  if (argc != 3) return 2;
  int failures = 0;
  auto check = [&](bool ok, const char* what) {
    if (!ok) std::fprintf(stderr, "installed_check: %s\n", what), ++failures;
  };
  check(std::string(CLEARROUTE_VERSION_STRING) == argv[2], "version.h is not the project's version");
  std::ifstream in(argv[1], std::ios::binary);
  std::stringstream glsl;
  glsl << in.rdbuf();
  check(!glsl.str().empty() && deformShaderLibrary() == glsl.str(), "the embedded deform.glsl is not the file");
  check(terrainProgram().vertex.rfind("#version 300 es", 0) == 0, "the terrain program has no #version line");

  const Ecef e = geodeticToEcef({0, 0, 0});                                  // core
  check(std::abs(e.x - 6378137.0) < 1e-6, "geodeticToEcef");
  check(perspective(45, 4.0 / 3, 10, 1000)[11] == -1, "perspective");         // core
  check(tileName({3, 4, 0}) == "0/3_4" && roadClassName(RoadClass::Primary) == "primary", "format");
  check(!makeFetcher("/nonexistent")->fetch("tileset.json").ok(), "stream");  // stream
  check(!validate(NavCameraOptions{}).hasErrors(), "nav");                  // nav
  check(!validate(DeformOptions{}).hasErrors(), "deform");                  // deform
  Route route;
  check(!OcclusionFreeView::create({}, route, {}).ok(), "the view refuses an empty route");
  FrameBuffers frame;
  clearFrame(CameraView{}, frame, ShadingOptions{});                         // render
  check(frame.depth.size() == 640u * 480u, "render");
  check(!validate(PanoramaOptions{}).hasErrors(), "panorama");              // panorama
  check(glMeshKey({1, 2}) != glMeshKey({2, 1}), "gl");                       // gl
  if (failures == 0) std::printf("installed_check: every component links and answers\n");
  return failures == 0 ? 0 : 1;
}
