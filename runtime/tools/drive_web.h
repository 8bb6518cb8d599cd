// clearroute-drive --export-web DIR: a drive as a static, offline web page that plays it in WebGL2
// with the deformation applied by the library's own vertex shader (deform_shader.h).
//
// DIR holds (the format in schemas/web-drive.md):
//   index.html, player.js       the player (runtime/tools/web/): one JS module over three.js
//   lib/three/...               three.js and its glTF, Draco and Meshopt loaders, copied from npm
//                               (tests/js/node_modules/three) into the build tree at build time
//   shaders/*.vert, *.frag      the GL renderer's programs as the library holds them (terrainProgram,
//                               lineProgram, carProgram): the same source, not a copy of it
//   tiles/X_Y.glb               every tile some frame draws, copied from the tileset
//   drive.json                  the drive: size, views, tiles, shading, line styles, byte offsets
//   drive.bin                   the route, then per frame its camera, the shader's uniforms as
//                               packDeformation packs them, its tiles, its field quantised to 16 bits
//                               and the route as the occlusion-free view places it
//   metrics.json                the drive's metrics, as clearroute-drive wrote them
// Browsers do not run module scripts or fetch files from file:// URLs, so the page is served over
// HTTP (any static server: python3 -m http.server -d DIR). It needs no network beyond that.
//
// The field is quantised per frame to 16 bits over its own range [lo, hi] (phi = lo + q (hi - lo)
// / 65535, lo and hi float32): at most half a step, (hi - lo) / 131070, from the float field (3.8e-6
// for phi in [0, 1]), and 0 stays exactly 0. A vertex moves on the screen by phi (q - p), so the
// quantisation moves it by at most that times |q - p|: docs/design/gpu.md gives the figures measured
// on Andorra.
//
// Nothing half-written: everything goes to DIR.partial, renamed to DIR by finish(); a WebExport
// destroyed before (a failed drive) removes it. An existing DIR is replaced only when it holds a
// previous export (its drive.json says so); any other existing non-empty DIR is an error.
// Frames and units: the tileset ENU frame (metres, z up); screen pixels x right, y down.
// Thread-safety: one object per export, used from one thread. Errors: nothing throws; files that
// cannot be read or written come back as errors naming them.
#pragma once

#include <clearroute/camera.h>
#include <clearroute/deform.h>
#include <clearroute/render.h>
#include <clearroute/result.h>
#include <clearroute/route.h>
#include <clearroute/tile.h>
#include <clearroute/tileset.h>
#include <clearroute/visibility.h>

#include <cstdint>
#include <filesystem>
#include <memory>
#include <span>
#include <string>
#include <vector>

namespace clearroute::tools {

/// A field's values quantised to 16 bits over their own range: value k is lo + q[k] (hi - lo) /
/// 65535. Non-finite values count as 0.
struct QuantisedField {
  float lo = 0, hi = 0;
  std::vector<std::uint16_t> q;
  [[nodiscard]] float value(std::size_t k) const;
};

/// Quantises `v` (pure; reuses `out`'s memory). lo and hi are the least and greatest values, so
/// 0 in a field that holds 0 is exact when lo is 0 (phi >= 0 after clampFlattening).
void quantiseField(std::span<const float> v, QuantisedField& out);

/// What the export is about, fixed for the drive.
struct WebExportSettings {
  std::filesystem::path dir;     ///< the page's directory
  std::filesystem::path assets;  ///< the player and three.js as the build laid them out (defaultWebAssets)
  std::string tiles;             ///< the tileset's location (a directory or an http(s) URL), for the tiles
  const TilesetInfo* tileset = nullptr;
  const Route* route = nullptr;
  int width = 640, height = 480;  ///< every frame's viewport, pixels
  double framesPerSecond = 10;
  bool perspective = true, occlusionFree = true;  ///< the views the drive rendered
  ShadingOptions shading;
  VisibilityOptions visibility;
};

/// One frame of the drive as the page needs it.
struct WebFrame {
  int index = 0;
  double timeS = 0, distanceM = 0;  ///< DriveFrame's
  Enu car;                          ///< the car's original position, ENU metres
  double headingRad = 0;
  CameraView camera;
  std::span<const std::shared_ptr<const TileMesh>> tiles;  ///< drawn, in drawing order
  const ViewDeformation* field = nullptr;                  ///< the occlusion-free view's; null: no field this frame
  const Route* placedRoute = nullptr;  ///< the route as the occlusion-free view draws it (null: the route)
};

/// The player and three.js laid out by the build (runtime/tools/CMakeLists.txt), or the directory
/// in $CLEARROUTE_WEB_ASSETS when set.
std::filesystem::path defaultWebAssets();

class WebExport {
 public:
  /// Starts DIR.partial. Errors: settings without a tileset or route; DIR exists, is not
  /// empty and is not a previous export; the assets are missing (three.js not installed when the
  /// tool was built: scripts/setup, then rebuild); DIR.partial cannot be written.
  static Result<std::unique_ptr<WebExport>> create(const WebExportSettings& settings);
  ~WebExport();
  WebExport(const WebExport&) = delete;
  WebExport& operator=(const WebExport&) = delete;

  /// Appends a frame to drive.bin. Errors: a camera whose viewport is not the export's, a field
  /// whose camera is not the frame's or that packDeformation refuses, a write that fails.
  ErrorList addFrame(const WebFrame& frame);

  /// Copies the drawn tiles (through the fetcher) and `metricsJson`, writes the shaders, drive.json
  /// and the player, and renames DIR.partial to DIR. Errors name the file that failed.
  ErrorList finish(const std::filesystem::path& metricsJson);

 private:
  struct State;
  explicit WebExport(std::unique_ptr<State> state);
  std::unique_ptr<State> state_;
};

}  // namespace clearroute::tools
