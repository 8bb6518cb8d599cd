// libFuzzer harness: the C API (clearroute.h) driven by a stream of calls decoded from the input,
// as a careless or hostile head unit might make them: routes from input bytes (ENU and WGS84,
// non-finite coordinates, any point count), updates with arbitrary frames and cameras (NaN, inf,
// huge, zero and negative viewports), the field, deformations of up to 2,048 vertices (null and
// aliased arrays), tiles by any index, views with arbitrary options, and tilesets whose
// tileset.json is the input's bytes.
//
// The tileset is a tiny bake the set-up made (CLEARROUTE_FUZZ_TILESET: a directory; ctest's
// fixture fuzz_c_api_tileset and scripts/fuzz make it with make_c_api_tileset.py: two 800 m tiles
// and their parent on the synthetic region's hairpins), opened once per process; ENU coordinates
// in the input are offsets from the scene's centre. Frames (cr_view_update: keyframes and the
// field) run in one input in 64, picked by a hash of the input (c_api_input.h), so that most
// inputs are argument checks and cheap calls and the update and keyframe path runs on a tiny
// scene.
// Besides ASan and UBSan, it checks the header's contract: every status is a cr_status, a failed
// call leaves a one-line message, a field's values lie in [0, 1], tile indices past the count
// are CR_ERROR_ARGUMENT, and a frame's tiles have the arrays their counts promise.
#include "c_api_input.h"

#include <clearroute/clearroute.h>

#include <nlohmann/json.hpp>

#include <unistd.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <string>
#include <vector>

namespace {

// The input, read front to back; past its end every read is 0. (Every read is its own statement:
// the order of function arguments is unspecified, and seeds must mean the same to every compiler.)
struct Input {
  const std::uint8_t* data;
  std::size_t size;
  std::size_t at = 0;

  [[nodiscard]] bool empty() const { return at >= size; }
  std::uint8_t byte() { return at < size ? data[at++] : 0; }
  std::uint16_t u16() {
    const std::uint8_t low = byte();
    return static_cast<std::uint16_t>(low | (byte() << 8));
  }
  double raw() {
    std::uint64_t bits = 0;
    for (int k = 0; k < 8; ++k) bits |= static_cast<std::uint64_t>(byte()) << (8 * k);
    double d;
    std::memcpy(&d, &bits, sizeof d);
    return d;
  }
  // Mostly a plain number near `scale` (the tileset's metres), sometimes an edge case.
  double number(double scale) {
    const std::uint8_t tag = byte();
    switch (tag) {
      case 0:
        return std::numeric_limits<double>::quiet_NaN();
      case 1:
        return std::numeric_limits<double>::infinity();
      case 2:
        return -std::numeric_limits<double>::infinity();
      case 3:
        return 0.0;
      case 4:
        return 1e308;
      case 5:
        return -1e308;
      case 6:
        return std::numeric_limits<double>::denorm_min();
      case 7:
        return raw();
      default:
        return static_cast<std::int16_t>(u16()) / 32768.0 * scale;
    }
  }
};

[[noreturn]] void contractBroken(const char* what) {
  std::fprintf(stderr, "fuzz_c_api: contract broken: %s (last error: %s)\n", what, cr_last_error());
  __builtin_trap();
}

// CLEARROUTE_FUZZ_VERBOSE=1 prints every failed call's message (to see how deep a seed reaches).
const bool kVerbose = std::getenv("CLEARROUTE_FUZZ_VERBOSE") != nullptr;

// Every call's status is one of the enum's, and a failure leaves a message of one line.
cr_status checked(cr_status status) {
  if (kVerbose)
    std::fprintf(stderr, "  status %d%s%s\n", static_cast<int>(status), status ? ": " : "",
                 status ? cr_last_error() : "");
  if (status < CR_OK || status > CR_ERROR_INTERNAL) contractBroken("a status outside cr_status");
  if (status == CR_ERROR_INTERNAL) contractBroken("CR_ERROR_INTERNAL (an exception or a bug)");
  if (status != CR_OK) {
    const char* message = cr_last_error();
    if (message == nullptr || message[0] == '\0') contractBroken("a failure without a message");
    if (std::strchr(message, '\n') != nullptr) contractBroken("a message of more than one line");
  }
  return status;
}

const std::filesystem::path& tilesetDir() {
  static const std::filesystem::path dir = [] {
    const char* env = std::getenv("CLEARROUTE_FUZZ_TILESET");
    if (env == nullptr || !std::filesystem::is_regular_file(std::filesystem::path(env) / "tileset.json")) {
      std::fprintf(stderr,
                   "fuzz_c_api: set CLEARROUTE_FUZZ_TILESET to a baked tileset directory (scripts/fuzz does)\n");
      std::abort();
    }
    return std::filesystem::path(env);
  }();
  return dir;
}

cr_tileset* sharedTileset() {
  static cr_tileset* tileset = [] {
    cr_tileset_options options;
    cr_tileset_options_init(&options);
    options.synchronous = 1;  // reproducible: tiles load inline
    cr_tileset* t = nullptr;
    if (cr_tileset_open(tilesetDir().c_str(), &options, &t) != CR_OK) {
      std::fprintf(stderr, "fuzz_c_api: cannot open %s: %s\n", tilesetDir().c_str(), cr_last_error());
      std::abort();
    }
    return t;
  }();
  return tileset;
}

// The centre of the baked box (tileset.json's bake bbox_deg) in the tileset's ENU frame, whose
// origin is the DEM's centre, kilometres away: inputs' ENU positions are offsets from it, so that
// they land in the scene. (0, 0, 0) when the tileset states no box.
const std::array<double, 3>& sceneCentre() {
  static const std::array<double, 3> centre = [] {
    std::ifstream file(tilesetDir() / "tileset.json");
    const auto doc = nlohmann::json::parse(file, nullptr, false);
    const auto box = doc.is_discarded() ? nlohmann::json()
                                        : doc.value("/extras/clearroute/bake/bbox_deg"_json_pointer, nlohmann::json());
    std::array<double, 3> enu{0, 0, 0};
    if (box.is_array() && box.size() == 4 &&
        std::all_of(box.begin(), box.end(), [](const auto& v) { return v.is_number(); })) {
      const double lon = (box[0].get<double>() + box[2].get<double>()) / 2;
      const double lat = (box[1].get<double>() + box[3].get<double>()) / 2;
      if (cr_tileset_to_enu(sharedTileset(), lon, lat, 0, enu.data()) != CR_OK) enu = {0, 0, 0};
    }
    return enu;
  }();
  return centre;
}

// A directory whose tiles/ and routing_graph.bin are the shared tileset's, for tileset.json
// files made of input bytes.
std::filesystem::path scratchTilesetName() {
  return std::filesystem::temp_directory_path() / ("clearroute-fuzz-c-api-" + std::to_string(::getpid()));
}

const std::filesystem::path& scratchTilesetDir() {
  static const std::filesystem::path dir = [] {
    const auto d = scratchTilesetName();
    std::filesystem::create_directories(d);
    std::error_code ec;
    std::filesystem::create_directory_symlink(std::filesystem::absolute(tilesetDir() / "tiles"), d / "tiles", ec);
    std::filesystem::create_symlink(std::filesystem::absolute(tilesetDir() / "routing_graph.bin"),
                                    d / "routing_graph.bin", ec);
    std::atexit([] {
      std::error_code ignored;
      std::filesystem::remove_all(scratchTilesetName(), ignored);
    });
    return d;
  }();
  return dir;
}

constexpr std::size_t kMaxOps = 48;
constexpr int kMaxUpdates = 3;  // in inputs that may run frames (c_api_input.h)
// Deformations of up to this many vertices: the calls have no size-dependent path, and larger
// arrays only cost the harness page faults (filling 20,000 took two thirds of its time).
constexpr std::size_t kMaxVertices = 2048;

void toEnu(const cr_tileset* tileset, Input& in) {
  const double lon = in.number(180);
  const double lat = in.number(90);
  const double height = in.number(3000);
  double enu[3];
  checked(cr_tileset_to_enu(tileset, lon, lat, height, enu));
}

void setRouteEnu(cr_view* view, Input& in) {
  const std::size_t count = in.byte();
  std::vector<double> points(count * 3);
  for (std::size_t k = 0; k < count; ++k) {
    const bool edge = (in.byte() & 15) == 0;
    // Around the scene's centre, 0.5 m steps, +-16 km.
    points[k * 3] = sceneCentre()[0] + (edge ? in.number(1e4) : static_cast<std::int16_t>(in.u16()) * 0.5);
    points[k * 3 + 1] = sceneCentre()[1] + (edge ? in.number(1e4) : static_cast<std::int16_t>(in.u16()) * 0.5);
    points[k * 3 + 2] = (in.byte() & 1) ? std::numeric_limits<double>::quiet_NaN() : in.number(3000);
  }
  checked(cr_view_set_route_enu(view, count > 0 ? points.data() : nullptr, count));
}

void setRouteWgs84(cr_view* view, Input& in) {
  const int perPoint = in.byte() % 5;
  const std::size_t count = in.byte();
  std::vector<double> values(count * static_cast<std::size_t>(std::max(perPoint, 1)));
  for (double& v : values) v = in.number(180);
  checked(cr_view_set_route_wgs84(view, values.empty() ? nullptr : values.data(), count, perPoint));
}

void queryRoute(const cr_view* view, Input& in) {
  double length = 0, unmatched = 0, point[3];
  checked(cr_view_route_length(view, (in.byte() & 7) ? &length : nullptr));
  checked(cr_view_route_unmatched_m(view, &unmatched));
  checked(cr_view_route_point(view, in.number(2e4), point));
  cr_camera camera;
  const double distance = in.number(2e4);
  checked(cr_view_navigation_camera(view, distance, (in.byte() & 7) ? &camera : nullptr));
}

// One of the frame's numbers, by index, for the fuzzer to spoil.
double* frameNumber(cr_frame& f, int k) {
  if (k < 16) return &f.camera.view[k];
  if (k < 32) return &f.camera.projection[k - 16];
  if (k < 35) return &f.camera.eye[k - 32];
  if (k < 38) return &f.car_enu[k - 35];
  switch (k) {
    case 38:
      return &f.camera.fovy_deg;
    case 39:
      return &f.time_s;
    case 40:
      return &f.car_distance_m;
    default:
      return &f.speed_mps;
  }
}

void update(cr_view* view, Input& in, double& time) {
  cr_frame frame{};
  double length = 0;
  const bool routed = cr_view_route_length(view, &length) == CR_OK;
  frame.car_distance_m = routed ? length * (in.byte() / 255.0) : in.number(1e4);
  if (routed) {
    cr_view_route_point(view, frame.car_distance_m, frame.car_enu);
    cr_view_navigation_camera(view, frame.car_distance_m, &frame.camera);
  }
  time += 0.1 * (1 + in.byte() % 20);
  frame.time_s = time;
  frame.speed_mps = in.byte() / 8.0;
  for (int spoiled = in.byte() % 4; spoiled > 0; --spoiled) {
    double* number = frameNumber(frame, in.byte() % 42);
    *number = in.number(1e4);
  }
  if (in.byte() % 8 == 0) {
    frame.camera.width = static_cast<std::int16_t>(in.u16());
    frame.camera.height = static_cast<std::int16_t>(in.u16());  // separate statements: read in order
  }
  cr_frame_result result{};
  const cr_status status = checked(cr_view_update(view, &frame, (in.byte() & 7) ? &result : nullptr));
  if (kVerbose)
    std::fprintf(stderr, "  update at %.0f m, %g s: field %d, %zu tiles, %d keyframes\n", frame.car_distance_m,
                 frame.time_s, result.has_field, result.tiles, result.keyframes_made);
  if (status == CR_OK || status == CR_ERROR_DATA) {
    // The field: [0, 1] everywhere, as many values as it says.
    cr_field field;
    if (checked(cr_view_field(view, &field)) != CR_OK) contractBroken("cr_view_field failed after an update");
    if (field.nx < 0 || field.ny < 0 || (field.nx * field.ny > 0) != (field.values != nullptr))
      contractBroken("a field whose size and values disagree");
    for (int k = 0; k < field.nx * field.ny; ++k)
      if (!(field.values[k] >= 0.0f && field.values[k] <= 1.0f)) contractBroken("a field value outside [0, 1]");
  }
}

void deform(const cr_view* view, Input& in) {
  const std::size_t count = std::min<std::size_t>(in.u16(), kMaxVertices);
  const std::uint8_t flags = in.byte();
  const double base = in.number(1e4), step = in.number(50);
  if (flags & 1) {
    std::vector<float> xyz(count * 3);
    for (std::size_t k = 0; k < xyz.size(); ++k)
      xyz[k] = static_cast<float>(sceneCentre()[k % 3] + base + step * static_cast<double>(k % 97) +
                                  static_cast<double>(k % 3) * 1000.0);
    std::vector<float> out(count * 3);
    const float* src = (flags & 2) && count > 0 ? nullptr : xyz.data();
    float* dst = (flags & 4) ? xyz.data() : ((flags & 8) && count > 0 ? nullptr : out.data());
    checked(cr_view_deform_positions(view, src, dst, count));
  } else {
    std::vector<double> enu(count * 3);
    for (std::size_t k = 0; k < enu.size(); ++k)
      enu[k] = sceneCentre()[k % 3] + base + step * static_cast<double>(k % 89) + static_cast<double>(k % 3) * 1000.0;
    std::vector<double> out(count * 3);
    const double* src = (flags & 2) && count > 0 ? nullptr : enu.data();
    double* dst = (flags & 4) ? enu.data() : ((flags & 8) && count > 0 ? nullptr : out.data());
    checked(cr_view_deform_draped(view, src, dst, count));
  }
}

void tiles(const cr_view* view, Input& in) {
  std::size_t count = 0;
  if (checked(cr_view_tile_count(view, &count)) != CR_OK) contractBroken("cr_view_tile_count failed");
  for (std::size_t index : {std::size_t{0}, count, count + 1, static_cast<std::size_t>(in.u16()), SIZE_MAX}) {
    cr_tile tile;
    const cr_status status = checked(cr_view_tile(view, index, &tile));
    if (index >= count && status != CR_ERROR_ARGUMENT) contractBroken("a tile index past the count was accepted");
    if (index < count) {
      if (status != CR_OK) contractBroken("a tile index below the count was refused");
      if (tile.vertex_count > 0 && (tile.positions == nullptr || tile.normals == nullptr || tile.texcoords == nullptr))
        contractBroken("a tile's vertex arrays are missing");
      if (tile.index_count > 0 && tile.indices == nullptr) contractBroken("a tile's indices are missing");
      for (std::size_t k = 0; k < tile.index_count; ++k)
        if (tile.indices[k] >= tile.vertex_count) contractBroken("a tile index past its vertices");
    }
  }
}

cr_view* newView(cr_tileset* tileset, Input& in, bool spoil) {
  cr_view_options options;
  cr_view_options_init(&options);
  options.prefetch_ahead_m = 0;  // synchronous loads: keep each input cheap
  options.draw_radius_m = 4000;
  if (spoil) {
    double* fields[] = {&options.frames_per_second,
                        &options.tilt_deg,
                        &options.distance_m,
                        &options.fovy_deg,
                        &options.car_screen_fraction,
                        &options.heading_smoothing_m,
                        &options.near_m,
                        &options.far_m,
                        &options.draw_radius_m,
                        &options.deform_radius_m,
                        &options.prefetch_ahead_m,
                        &options.prefetch_radius_m};
    for (int spoiled = 1 + in.byte() % 3; spoiled > 0; --spoiled) {
      const std::uint8_t which = in.byte() % 14;
      if (which < 12)
        *fields[which] = in.number(1e4);
      else
        (which == 12 ? options.width : options.height) = static_cast<std::int16_t>(in.u16());
    }
    // Huge radii and prefetch make a frame load the whole tileset: legal, but slow to fuzz.
    options.draw_radius_m = std::min(options.draw_radius_m, 8000.0);
    options.deform_radius_m = std::min(options.deform_radius_m, 8000.0);
    options.prefetch_ahead_m = std::min(options.prefetch_ahead_m, 3000.0);
    options.prefetch_radius_m = std::min(options.prefetch_radius_m, 2000.0);
  }
  cr_view* view = nullptr;
  const cr_status status = checked(cr_view_create(tileset, &options, &view));
  if ((status == CR_OK) != (view != nullptr)) contractBroken("cr_view_create's status and handle disagree");
  return view;
}

void openFromInput(Input& in) {
  const std::size_t wanted = in.u16();
  const std::size_t size = std::min(wanted, in.size - std::min(in.at, in.size));
  const auto path = scratchTilesetDir() / "tileset.json";
  std::ofstream(path, std::ios::binary | std::ios::trunc)
      .write(reinterpret_cast<const char*>(in.data + in.at), static_cast<std::streamsize>(size));
  in.at += size;
  cr_tileset_options options;
  cr_tileset_options_init(&options);
  options.synchronous = 1;
  cr_tileset* tileset = nullptr;
  const cr_status status = checked(cr_tileset_open(scratchTilesetDir().c_str(), &options, &tileset));
  if ((status == CR_OK) != (tileset != nullptr)) contractBroken("cr_tileset_open's status and handle disagree");
  if (tileset != nullptr) {
    toEnu(tileset, in);
    cr_view* view = newView(tileset, in, false);
    cr_view_destroy(view);
    cr_tileset_close(tileset);
  }
}

void nullArguments(cr_view* view) {
  cr_tileset* none = nullptr;
  double d3[3];
  if (checked(cr_tileset_open(nullptr, nullptr, &none)) != CR_ERROR_ARGUMENT) contractBroken("open(NULL)");
  if (checked(cr_tileset_to_enu(nullptr, 0, 0, 0, d3)) != CR_ERROR_ARGUMENT) contractBroken("to_enu(NULL)");
  if (checked(cr_view_update(view, nullptr, nullptr)) != CR_ERROR_ARGUMENT) contractBroken("update(view, NULL)");
  if (checked(cr_view_field(view, nullptr)) != CR_ERROR_ARGUMENT) contractBroken("field(view, NULL)");
  if (checked(cr_view_tile_count(view, nullptr)) != CR_ERROR_ARGUMENT) contractBroken("tile_count(view, NULL)");
  if (checked(cr_view_tile(view, 0, nullptr)) != CR_ERROR_ARGUMENT) contractBroken("tile(view, 0, NULL)");
  if (checked(cr_view_deform_positions(view, nullptr, nullptr, 1)) != CR_ERROR_ARGUMENT)
    contractBroken("deform_positions(NULL, NULL, 1)");
  if (checked(cr_view_deform_draped(view, nullptr, nullptr, 1)) != CR_ERROR_ARGUMENT)
    contractBroken("deform_draped(NULL, NULL, 1)");
  if (checked(cr_view_set_route_enu(view, nullptr, 2)) != CR_ERROR_ARGUMENT) contractBroken("set_route_enu(NULL, 2)");
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  Input in{data, size};
  cr_tileset* tileset = sharedTileset();
  cr_view* view = newView(tileset, in, (in.byte() & 3) == 0);
  if (view == nullptr) view = newView(tileset, in, false);
  double time = 0;
  int updates = clearroute::fuzz::mayUpdate({data, size}) ? 0 : kMaxUpdates;
  for (std::size_t op = 0; op < kMaxOps && !in.empty(); ++op) {
    switch (in.byte() % 10) {
      case 0:
        setRouteEnu(view, in);
        break;
      case 1:
        setRouteWgs84(view, in);
        break;
      case 2:
        queryRoute(view, in);
        break;
      case 3:
        if (updates++ < kMaxUpdates) update(view, in, time);
        break;
      case 4:
        deform(view, in);
        break;
      case 5:
        tiles(view, in);
        break;
      case 6:
        toEnu(tileset, in);
        break;
      case 7: {
        cr_view* other = newView(tileset, in, true);
        if (other != nullptr) {
          cr_view_destroy(view);
          view = other;
        }
        break;
      }
      case 8:
        openFromInput(in);
        break;
      default:
        nullArguments(view);
        break;
    }
  }
  cr_view_destroy(view);
  return 0;
}
