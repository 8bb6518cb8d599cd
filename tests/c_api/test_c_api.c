/* The C API (clearroute.h), in C11, linked against the library.
 *   test_c_api                       argument and error handling that needs no data
 *   test_c_api TILESET REFERENCE.bin  a short Andorra drive through the C API, checked against the
 *                                    C++ API's answers for the same drive (c_api_reference.cpp):
 *                                    cameras, cars, fields, deformed tile vertices and draped route
 *                                    points equal bit for bit; then the errors a tileset allows.
 * Prints one line per failed check and exits 1 when any failed. */
#include <clearroute/clearroute.h>

#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static int failures = 0;

#define CHECK(cond, ...)                               \
  do {                                                 \
    if (!(cond)) {                                     \
      ++failures;                                      \
      fprintf(stderr, "%s:%d: ", __FILE__, __LINE__); \
      fprintf(stderr, __VA_ARGS__);                    \
      fprintf(stderr, "\n");                           \
    }                                                  \
  } while (0)

/* The reference file, read front to back. */
typedef struct reader {
  FILE* file;
  int ok;
} reader;

static void take(reader* r, void* out, size_t size, size_t count) {
  if (r->ok && fread(out, size, count, r->file) != count) r->ok = 0;
}
static double take_double(reader* r) {
  double v = 0;
  take(r, &v, sizeof v, 1);
  return v;
}
static int32_t take_i32(reader* r) {
  int32_t v = 0;
  take(r, &v, sizeof v, 1);
  return v;
}
static uint64_t take_u64(reader* r) {
  uint64_t v = 0;
  take(r, &v, sizeof v, 1);
  return v;
}

/* Calls that need no data: null handles and pointers, defaults, a missing tileset. */
static void test_without_data(void) {
  CHECK(strcmp(cr_version(), CLEARROUTE_VERSION_STRING) == 0, "cr_version %s, header %s", cr_version(),
        CLEARROUTE_VERSION_STRING);
  cr_tileset_options topt;
  cr_tileset_options_init(&topt);
  CHECK(topt.cache_budget_bytes == ((size_t)64 << 20) && topt.loader_threads == 1 && topt.synchronous == 0,
        "tileset defaults");
  cr_view_options vopt;
  cr_view_options_init(&vopt);
  CHECK(vopt.frames_per_second == 10 && vopt.tilt_deg == 30 && vopt.width == 640 && vopt.height == 480,
        "view defaults");

  cr_tileset* tileset = (cr_tileset*)1;
  CHECK(cr_tileset_open(NULL, NULL, &tileset) == CR_ERROR_ARGUMENT, "null location");
  CHECK(cr_tileset_open("/nonexistent/tiles", NULL, NULL) == CR_ERROR_ARGUMENT, "null out");
  CHECK(cr_tileset_open("/nonexistent/tiles", NULL, &tileset) == CR_ERROR_TILESET, "missing tileset");
  CHECK(tileset == NULL, "a failed open leaves *out NULL");
  CHECK(strstr(cr_last_error(), "/nonexistent/tiles") != NULL, "the message names the tileset: %s", cr_last_error());
  topt.cache_budget_bytes = 0;
  CHECK(cr_tileset_open("/nonexistent/tiles", &topt, &tileset) != CR_OK, "zero budget");

  cr_view* view = NULL;
  CHECK(cr_view_create(NULL, NULL, &view) == CR_ERROR_ARGUMENT && view == NULL, "view over no tileset");
  CHECK(cr_view_update(NULL, NULL, NULL) == CR_ERROR_ARGUMENT, "update of no view");
  cr_field field;
  CHECK(cr_view_field(NULL, &field) == CR_ERROR_ARGUMENT, "field of no view");
  float xyz[3] = {1, 2, 3};
  CHECK(cr_view_deform_positions(NULL, xyz, xyz, 1) == CR_ERROR_ARGUMENT, "deform with no view");
  CHECK(strlen(cr_last_error()) > 0, "a message for every failure");
  cr_view_destroy(NULL);
  cr_tileset_close(NULL);
}

static int same_bytes(const void* a, const void* b, size_t n) { return memcmp(a, b, n) == 0; }

/* The drive of c_api_reference.cpp through the C API. */
static void test_drive(const char* tiles, const char* reference_path) {
  reader r = {fopen(reference_path, "rb"), 1};
  if (r.file == NULL) {
    CHECK(0, "%s: cannot read", reference_path);
    return;
  }
  char magic[8];
  take(&r, magic, 1, 8);
  CHECK(r.ok && memcmp(magic, "CRCAPI1", 8) == 0, "%s: not a reference file", reference_path);
  const double fps = take_double(&r), speed = take_double(&r), start = take_double(&r);
  const uint64_t frames = take_u64(&r), tile_every = take_u64(&r), draped_points = take_u64(&r);
  const uint64_t point_count = take_u64(&r);
  double* polyline = malloc(sizeof(double) * 3 * point_count);
  take(&r, polyline, sizeof(double), 3 * point_count);
  const double length_expected = take_double(&r);

  cr_tileset_options topt;
  cr_tileset_options_init(&topt);
  topt.synchronous = 1; /* as the reference: every wanted tile is loaded in the frame */
  cr_tileset* tileset = NULL;
  cr_status s = cr_tileset_open(tiles, &topt, &tileset);
  CHECK(s == CR_OK, "open %s: %s", tiles, cr_last_error());
  cr_view_options vopt;
  cr_view_options_init(&vopt);
  vopt.frames_per_second = fps;
  cr_view* view = NULL;
  if (s == CR_OK) s = cr_view_create(tileset, &vopt, &view);
  CHECK(s == CR_OK, "create: %s", cr_last_error());
  cr_frame frame;
  memset(&frame, 0, sizeof frame);
  if (s == CR_OK) {
    CHECK(cr_view_update(view, &frame, NULL) == CR_ERROR_STATE, "an update before the route is a state error");
    s = cr_view_set_route_wgs84(view, polyline, (size_t)point_count, 3);
  }
  CHECK(s == CR_OK, "route: %s", cr_last_error());
  double length = 0, unmatched = -1;
  CHECK(s != CR_OK || (cr_view_route_length(view, &length) == CR_OK && length == length_expected),
        "route length %.17g, C++ %.17g", length, length_expected);
  CHECK(s != CR_OK || (cr_view_route_unmatched_m(view, &unmatched) == CR_OK && unmatched == 0),
        "route 1 lies on the baked roads all along (unmatched %.1f m)", unmatched);

  float* deformed = NULL;
  size_t deformed_capacity = 0;
  float* expected_xyz = NULL;
  float* values = NULL;
  size_t fields = 0, tiles_compared = 0, vertices_compared = 0;
  for (uint64_t i = 0; i < frames && s == CR_OK && r.ok && failures == 0; ++i) {
    const double t = (double)i / fps, d = start + speed * t;
    /* The camera and the car, from the C API, equal to the C++ API's. */
    cr_camera camera;
    CHECK(cr_view_navigation_camera(view, d, &camera) == CR_OK, "camera: %s", cr_last_error());
    double view_m[16], projection[16], eye[3], car[3];
    take(&r, view_m, sizeof(double), 16);
    take(&r, projection, sizeof(double), 16);
    take(&r, eye, sizeof(double), 3);
    const int32_t width = take_i32(&r), height = take_i32(&r);
    const double fovy = take_double(&r);
    take(&r, car, sizeof(double), 3);
    CHECK(same_bytes(view_m, camera.view, sizeof view_m) && same_bytes(projection, camera.projection, sizeof projection) &&
              same_bytes(eye, camera.eye, sizeof eye) && width == camera.width && height == camera.height &&
              fovy == camera.fovy_deg,
          "frame %llu: the camera differs from the C++ API's", (unsigned long long)i);
    frame.time_s = t;
    frame.car_distance_m = d;
    frame.speed_mps = speed;
    CHECK(cr_view_route_point(view, d, frame.car_enu) == CR_OK && same_bytes(car, frame.car_enu, sizeof car),
          "frame %llu: the car differs", (unsigned long long)i);
    frame.camera = camera;
    cr_frame_result result;
    s = cr_view_update(view, &frame, &result);
    CHECK(s == CR_OK, "frame %llu: update: %s", (unsigned long long)i, cr_last_error());
    CHECK(result.side_violations == 0 && result.fold_overs == 0 && result.tiles_missing == 0,
          "frame %llu: %d side violations, %d fold-overs, %zu tiles missing", (unsigned long long)i,
          result.side_violations, result.fold_overs, result.tiles_missing);

    /* The field. */
    const int32_t has_field = take_i32(&r);
    cr_field field;
    CHECK(cr_view_field(view, &field) == CR_OK, "field: %s", cr_last_error());
    CHECK(result.has_field == has_field && (field.values != NULL) == (has_field != 0),
          "frame %llu: field %d, C++ %d", (unsigned long long)i, result.has_field, has_field);
    if (has_field) {
      const int32_t nx = take_i32(&r), ny = take_i32(&r);
      const double x0 = take_double(&r), y0 = take_double(&r), step = take_double(&r), plane = take_double(&r);
      const size_t n = (size_t)nx * (size_t)ny;
      values = realloc(values, sizeof(float) * (n > 0 ? n : 1));
      take(&r, values, sizeof(float), n);
      CHECK(field.nx == nx && field.ny == ny && field.x0 == x0 && field.y0 == y0 && field.step == step &&
                field.plane_height_m == plane,
            "frame %llu: field placement %d x %d at (%.3f, %.3f) step %.4f differs from the C++ API's %d x %d at "
            "(%.3f, %.3f) step %.4f",
            (unsigned long long)i, field.nx, field.ny, field.x0, field.y0, field.step, nx, ny, x0, y0, step);
      CHECK(field.nx == nx && field.ny == ny && same_bytes(values, field.values, sizeof(float) * n),
            "frame %llu: field values differ", (unsigned long long)i);
      CHECK(same_bytes(&field.camera, &camera, sizeof camera), "frame %llu: the field's camera is not the frame's",
            (unsigned long long)i);
      ++fields;
    }

    /* The frame's tiles, and every kTileEvery-th frame their vertices deformed. */
    const uint64_t tile_count = take_u64(&r);
    size_t count = 0;
    CHECK(cr_view_tile_count(view, &count) == CR_OK && count == tile_count, "frame %llu: %zu tiles, C++ %llu",
          (unsigned long long)i, count, (unsigned long long)tile_count);
    int32_t* addresses = malloc(sizeof(int32_t) * 2 * (tile_count > 0 ? tile_count : 1));
    uint64_t* vertex_counts = malloc(sizeof(uint64_t) * (tile_count > 0 ? tile_count : 1));
    for (uint64_t k = 0; k < tile_count; ++k) {
      addresses[2 * k] = take_i32(&r);
      addresses[2 * k + 1] = take_i32(&r);
      vertex_counts[k] = take_u64(&r);
    }
    for (uint64_t k = 0; k < tile_count && count == tile_count; ++k) {
      cr_tile tile;
      CHECK(cr_view_tile(view, (size_t)k, &tile) == CR_OK, "tile: %s", cr_last_error());
      CHECK(tile.x == addresses[2 * k] && tile.y == addresses[2 * k + 1] && tile.vertex_count == vertex_counts[k],
            "frame %llu: tile %llu is %d_%d, C++ %d_%d", (unsigned long long)i, (unsigned long long)k, tile.x, tile.y,
            addresses[2 * k], addresses[2 * k + 1]);
      if (i % tile_every != 0) continue;
      const size_t n = 3 * (size_t)vertex_counts[k];
      if (n > deformed_capacity) {
        deformed_capacity = n;
        deformed = realloc(deformed, sizeof(float) * n);
        expected_xyz = realloc(expected_xyz, sizeof(float) * n);
      }
      take(&r, expected_xyz, sizeof(float), n);
      CHECK(cr_view_deform_positions(view, tile.positions, deformed, tile.vertex_count) == CR_OK, "deform: %s",
            cr_last_error());
      CHECK(same_bytes(deformed, expected_xyz, sizeof(float) * n), "frame %llu: tile %d_%d deformed differently",
            (unsigned long long)i, tile.x, tile.y);
      ++tiles_compared;
      vertices_compared += (size_t)vertex_counts[k];
    }
    free(addresses);
    free(vertex_counts);

    /* Route points ahead, draped and deformed. */
    for (uint64_t k = 0; k < draped_points; ++k) {
      double expected[3], point[3], out[3];
      take(&r, expected, sizeof(double), 3);
      cr_view_route_point(view, d + 10.0 * (double)k, point);
      CHECK(cr_view_deform_draped(view, point, out, 1) == CR_OK && same_bytes(out, expected, sizeof out),
            "frame %llu: route point %llu draped differently", (unsigned long long)i, (unsigned long long)k);
    }
  }
  CHECK(r.ok, "%s: truncated", reference_path);
  CHECK(fields > 0, "no frame had a field");
  printf("C API drive: %llu frames, %zu fields, %zu tiles (%zu vertices) deformed, %llu draped points per frame: all "
         "equal bit for bit to the C++ API's\n",
         (unsigned long long)frames, fields, tiles_compared, vertices_compared, (unsigned long long)draped_points);

  /* The errors a tileset allows. */
  if (view != NULL) {
    const double outside[] = {10.0, 10.0, 10.01, 10.01}; /* lon, lat in Africa */
    CHECK(cr_view_set_route_wgs84(view, outside, 2, 2) == CR_ERROR_ROUTE, "a route outside the tileset");
    CHECK(strstr(cr_last_error(), "route") != NULL, "the message says what: %s", cr_last_error());
    CHECK(cr_view_set_route_wgs84(view, polyline, 1, 3) == CR_ERROR_ROUTE, "a route of one point");
    CHECK(cr_view_set_route_wgs84(view, polyline, (size_t)point_count, 4) == CR_ERROR_ARGUMENT, "4 values a point");
    double nan_route[6] = {1.5, 42.5, 0, NAN, 42.5, 0};
    CHECK(cr_view_set_route_wgs84(view, nan_route, 2, 3) == CR_ERROR_ROUTE, "a non-finite coordinate");
    double high_route[6] = {1.5, 42.5, 0, 1.51, 42.5, 1e77}; /* found by fuzz_c_api */
    CHECK(cr_view_set_route_wgs84(view, high_route, 2, 3) == CR_ERROR_ROUTE, "a height of 1e77 m");
    frame.camera.width = 0;
    CHECK(cr_view_update(view, &frame, NULL) == CR_ERROR_ARGUMENT, "a zero viewport");
    frame.camera.width = 640;
    const double view0 = frame.camera.view[0];
    frame.camera.view[0] = NAN;
    CHECK(cr_view_update(view, &frame, NULL) == CR_ERROR_ARGUMENT, "a non-finite camera");
    frame.camera.view[0] = view0;
    /* Found by fuzz_c_api: an eye 1e17 m away, and a car 1e17 m before the route's start, made the
     * frame's sight-line walks step for ever (20 m added to 1e17 m is 1e17 m). */
    const double eye0 = frame.camera.eye[0], car0 = frame.car_distance_m;
    frame.camera.eye[0] = 1e17;
    frame.car_distance_m = -1e17;
    frame.time_s += 0.1;
    CHECK(cr_view_update(view, &frame, NULL) == CR_OK, "a frame seen from 1e17 m away: %s", cr_last_error());
    frame.camera.eye[0] = eye0;
    frame.car_distance_m = car0;
    const double car_e = frame.car_enu[0]; /* and a car 3.5e306 m east (fuzz_c_api: UBSan, int casts) */
    frame.car_enu[0] = 3.5e306;
    frame.time_s += 0.1;
    CHECK(cr_view_update(view, &frame, NULL) == CR_OK, "a car 3.5e306 m away: %s", cr_last_error());
    frame.car_enu[0] = car_e;
    /* A view whose navigation camera stands 1e12 m behind the car: its keyframes' sight lines
     * spanned a box of 1e20 floor cells (an int overflow, then an allocation that throws). */
    cr_view_options far_options;
    cr_view_options_init(&far_options);
    far_options.distance_m = 1e12;
    far_options.far_m = 1e13; /* the car must lie within the clip planes */
    cr_view* far_view = NULL;
    CHECK(cr_view_create(tileset, &far_options, &far_view) == CR_OK &&
              cr_view_set_route_wgs84(far_view, polyline, (size_t)point_count, 3) == CR_OK,
          "a view with a camera 1e12 m back: %s", cr_last_error());
    cr_camera far_camera;
    if (far_view != NULL && cr_view_navigation_camera(far_view, start, &far_camera) == CR_OK) {
      cr_frame far_frame = frame;
      far_frame.camera = far_camera;
      far_frame.car_distance_m = start;
      CHECK(cr_view_route_point(far_view, start, far_frame.car_enu) == CR_OK &&
                cr_view_update(far_view, &far_frame, NULL) == CR_OK,
            "a frame from a camera 1e12 m back: %s", cr_last_error());
    }
    cr_view_destroy(far_view);
    size_t index_out = 0;
    cr_tile tile;
    CHECK(cr_view_tile_count(view, &index_out) == CR_OK &&
              cr_view_tile(view, index_out, &tile) == CR_ERROR_ARGUMENT,
          "a tile index past the end");
    double length_after = 0;
    CHECK(cr_view_route_length(view, &length_after) == CR_OK && length_after == length_expected,
          "the view keeps its route after failed route calls");
  }
  cr_view_destroy(view);
  cr_tileset_close(tileset);
  free(polyline);
  free(deformed);
  free(expected_xyz);
  free(values);
  fclose(r.file);
}

int main(int argc, char** argv) {
  test_without_data();
  if (argc == 3) test_drive(argv[1], argv[2]);
  else if (argc != 1) {
    fprintf(stderr, "usage: test_c_api [TILESET REFERENCE.bin]\n");
    return 2;
  }
  if (failures > 0) fprintf(stderr, "test_c_api: %d checks failed\n", failures);
  return failures > 0 ? 1 : 0;
}
