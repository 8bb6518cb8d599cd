/* clearroute C API: the occlusion-free navigation view (Takahashi et al. 2006) for a head unit
 * written in C, over the C++ runtime: TileStream (tile_cache.h), RouteMatcher (route_match.h) and
 * OcclusionFreeView (occlusion_free_view.h). Implemented in runtime/src/c_api/clearroute.cpp, a
 * thin facade: every call marshals its arguments to one of those objects and back.
 *
 * Use, per view:
 *   cr_tileset_open     a tileset directory or http(s) URL, with a cache budget
 *   cr_view_create      a view over it (the navigation camera's options, the display's frame rate)
 *   cr_view_set_route_* the head unit's route as a polyline (WGS84 or tileset ENU), matched to
 *                       the baked roads; again whenever the route changes
 *   every frame:        cr_view_update (the car along the route and the frame's camera), then
 *                       cr_view_field (the flattening as a float texture for a vertex shader) or
 *                       cr_view_deform_positions / cr_view_deform_draped (the CPU path), and
 *                       cr_view_tile / cr_view_tile_count for the frame's decoded tiles
 *   cr_view_destroy, cr_tileset_close
 *
 * Frames and units (the same as the C++ API's, geodesy.h and projection.h):
 *   WGS84     longitude and latitude in degrees (east and north positive), height in metres
 *             above the WGS84 ellipsoid.
 *   ENU       the tileset's east-north-up frame: metres, x east, y north, z up, tangent to the
 *             ellipsoid at the tileset's origin. Every position this API takes or gives that is
 *             not WGS84 is ENU.
 *   eye       the camera frame (OpenGL): metres, the camera at the origin looking down -z, y up.
 *   clip      OpenGL clip space, NDC z in [-1, 1] from the near to the far plane.
 *   screen    pixels, x right from the left edge, y DOWN from the top edge.
 *   matrices  4 x 4, column-major: element (row r, column c) is m[c * 4 + r].
 *   time      seconds on the caller's monotonic clock (only differences matter).
 *   distance  along the route: metres of 3D arc length from the route's first point.
 *
 * Errors: every call returns a cr_status (CR_OK, or what kind of failure); the message of the
 * last failed call on the calling thread is cr_last_error() (thread-local: each thread sees its
 * own). No C++ exception crosses this boundary: each call catches everything. Bad data (an
 * unreadable tileset, a route off the roads, a corrupt tile) is never fatal: the call fails or
 * reports it and the handles stay usable.
 * Thread-safety: a handle must not be used by two threads at once (a view and its tileset
 * count as one handle); different tilesets and their views are independent. cr_last_error,
 * cr_version and the *_init functions may be called from any thread.
 * Memory: pointers the API returns (cr_field.values, cr_tile's arrays, cr_last_error's text)
 * are borrowed: valid until the next call that changes the handle they came from (named in each
 * comment), or the next failing call on the thread for cr_last_error.
 */
#ifndef CLEARROUTE_CLEARROUTE_H
#define CLEARROUTE_CLEARROUTE_H

#include <clearroute/c_export.h>
#include <clearroute/version.h>

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

/* What a call did. */
typedef enum cr_status {
  CR_OK = 0,
  CR_ERROR_ARGUMENT = 1, /* a null handle or pointer, a non-finite number, a count or option out of range */
  CR_ERROR_TILESET = 2,  /* the tileset or its routing graph cannot be fetched or read */
  CR_ERROR_ROUTE = 3,    /* the route cannot be used (fewer than two points, outside the tileset, ...) */
  CR_ERROR_STATE = 4,    /* the call needs a route and the view has none yet */
  CR_ERROR_DATA = 5,     /* cr_view_update: bad data in this frame (a tile that failed, a keyframe that
                          * failed); the frame is still usable: its field is whatever the view has */
  CR_ERROR_INTERNAL = 6  /* an unexpected failure (out of memory, a bug); the handle stays usable */
} cr_status;

/* The message of the last call on this thread that did not return CR_OK ("" if none): one line
 * naming the input and the problem. Borrowed: valid until the next failing call on this thread. */
CLEARROUTE_C_EXPORT const char* cr_last_error(void);

/* The library's version, "MAJOR.MINOR.PATCH" (CLEARROUTE_VERSION_STRING of the library as built,
 * which may differ from the header's when an application runs against another shared library). */
CLEARROUTE_C_EXPORT const char* cr_version(void);

/* ---- the tileset ---- */

typedef struct cr_tileset cr_tileset;

typedef struct cr_tileset_options {
  size_t cache_budget_bytes; /* decoded tiles kept in memory, bytes (> 0); default 64 MiB */
  int loader_threads;        /* background fetch and decode threads (>= 1 unless synchronous); default 1 */
  double wait_budget_ms;     /* the longest a frame waits for tiles in flight, ms (>= 0); default 2 */
  int synchronous;           /* 1: no threads, tiles load inline in cr_view_update (reproducible runs);
                              * default 0 */
} cr_tileset_options;

/* Fills the defaults above. */
CLEARROUTE_C_EXPORT void cr_tileset_options_init(cr_tileset_options* options);

/* Opens a tileset: `location` is a directory holding tileset.json, tiles/ and routing_graph.bin,
 * or an http(s):// URL of one (UTF-8, NUL-terminated). `options` may be NULL (the defaults).
 * On success *out is a new handle (close it with cr_tileset_close); on failure *out is NULL.
 * Errors: CR_ERROR_ARGUMENT (null pointers, invalid options), CR_ERROR_TILESET (tileset.json or
 * routing_graph.bin missing, unreachable or malformed). */
CLEARROUTE_C_EXPORT cr_status cr_tileset_open(const char* location, const cr_tileset_options* options,
                                              cr_tileset** out);

/* Closes the tileset: stops its loader threads, frees its tiles. NULL is allowed. Every view made
 * over it must be destroyed first. */
CLEARROUTE_C_EXPORT void cr_tileset_close(cr_tileset* tileset);

/* WGS84 (degrees, metres above the ellipsoid) to the tileset's ENU frame (metres), out_enu[3].
 * Errors: CR_ERROR_ARGUMENT (null pointers, non-finite input, latitude outside [-90, 90]). */
CLEARROUTE_C_EXPORT cr_status cr_tileset_to_enu(const cr_tileset* tileset, double lon_deg, double lat_deg,
                                                double height_m, double out_enu[3]);

/* ---- the view ---- */

typedef struct cr_view cr_view;

/* A camera: what a renderer needs to draw one frame (projection.h CameraView). */
typedef struct cr_camera {
  double view[16];       /* world (ENU metres) -> eye (metres), column-major, a rigid transform */
  double projection[16]; /* eye -> clip (OpenGL), column-major: perspective or orthographic */
  double eye[3];         /* the camera's position, ENU metres */
  int width, height;     /* the viewport, pixels (1 .. 8192) */
  double fovy_deg;       /* vertical field of view, degrees (full angle) */
} cr_camera;

/* How a view is made. The navigation camera's fields are the Takahashi et al. 2006, Sec. 3.1
 * camera (camera.h NavCameraOptions): the view places the cameras of the keyframes it makes
 * ahead of the car with them, and cr_view_navigation_camera returns them. */
typedef struct cr_view_options {
  double frames_per_second;   /* the display's nominal frame rate, Hz (> 0); default 10 */
  double tilt_deg;            /* view direction below the horizontal, degrees, in [20, 70]; default 30 */
  double distance_m;          /* eye to car, metres (> 0); default 1000 */
  double fovy_deg;            /* vertical field of view, degrees, in (0, 180); default 45 */
  int width, height;          /* viewport, pixels (> 0); default 640 x 480 */
  double car_screen_fraction; /* the car's screen y / height from the top, in [0, 1]; default 0.8 */
  double heading_smoothing_m; /* Gaussian sigma of the camera heading along the route, metres; default 150 */
  double near_m, far_m;       /* clip planes, metres, 0 < near < far; default 10 and 20000 */
  double draw_radius_m;       /* a frame draws the tiles within this distance of the car (horizontal,
                               * metres) that are in its camera's frustum; default 8000 */
  double deform_radius_m;     /* the deformation area's radius around the car, metres (> 0); default
                               * 5000; its tiles are loaded too */
  double prefetch_ahead_m;    /* tiles along this much route ahead of the car are loaded in the
                               * background, metres (>= 0; 0: none); default 3000 */
  double prefetch_radius_m;   /* ... those within this distance of it, metres; default 2000 */
} cr_view_options;

/* Fills the defaults above. */
CLEARROUTE_C_EXPORT void cr_view_options_init(cr_view_options* options);

/* A view over `tileset`, which must outlive it. `options` may be NULL (the defaults). The view has
 * no route until cr_view_set_route_*. On failure *out is NULL.
 * Errors: CR_ERROR_ARGUMENT (null pointers, invalid options: the message names the field). */
CLEARROUTE_C_EXPORT cr_status cr_view_create(cr_tileset* tileset, const cr_view_options* options, cr_view** out);

/* Destroys the view. NULL is allowed. */
CLEARROUTE_C_EXPORT void cr_view_destroy(cr_view* view);

/* Sets the route (replacing any earlier one and forgetting its keyframes) from a WGS84 polyline:
 * point_count points of values_per_point doubles each, [lon, lat] (2) or [lon, lat, height] (3;
 * NaN where unknown), degrees and metres above the ellipsoid. It is matched to the baked roads
 * (route_match.h): where no road lies within 25 m the route keeps the polyline's points (not an
 * error; cr_view_route_unmatched_m gives their length).
 * Errors: CR_ERROR_ARGUMENT (null pointers, values_per_point not 2 or 3), CR_ERROR_ROUTE (fewer than
 * two distinct points, non-finite or out-of-range coordinates, points outside the tileset, too many
 * points or too long). On error the view keeps its earlier route. */
CLEARROUTE_C_EXPORT cr_status cr_view_set_route_wgs84(cr_view* view, const double* points, size_t point_count,
                                                      int values_per_point);

/* The same from an ENU polyline: point_count points of [x, y, z] metres (z NaN where unknown). */
CLEARROUTE_C_EXPORT cr_status cr_view_set_route_enu(cr_view* view, const double* points_enu, size_t point_count);

/* The route's length (metres of 3D arc length). Errors: CR_ERROR_ARGUMENT, CR_ERROR_STATE. */
CLEARROUTE_C_EXPORT cr_status cr_view_route_length(const cr_view* view, double* length_m);

/* How much of the route runs where no baked road was found (metres, along the route). */
CLEARROUTE_C_EXPORT cr_status cr_view_route_unmatched_m(const cr_view* view, double* unmatched_m);

/* The route's point at distance_m metres along it (clamped to the route), out_enu[3] ENU metres.
 * Errors: CR_ERROR_ARGUMENT (null pointers, non-finite distance), CR_ERROR_STATE. */
CLEARROUTE_C_EXPORT cr_status cr_view_route_point(const cr_view* view, double distance_m, double out_enu[3]);

/* The navigation camera for the car at distance_m metres along the route, with the view's options
 * (the camera the view predicts for its keyframes): behind and above the car, looking along the
 * smoothed heading. Errors: CR_ERROR_ARGUMENT, CR_ERROR_STATE. */
CLEARROUTE_C_EXPORT cr_status cr_view_navigation_camera(const cr_view* view, double distance_m, cr_camera* out);

/* One frame's input. */
typedef struct cr_frame {
  double time_s;         /* the frame's time, seconds (monotonic; only differences matter) */
  double car_distance_m; /* the car along the route, metres (cr_view_route_point gives the point) */
  double speed_mps;      /* the car's speed, metres per second (>= 0): keyframes are placed ahead */
  double car_enu[3];     /* the car as drawn, ENU metres: the deformation's plane is at its height */
  cr_camera camera;      /* this frame's camera */
} cr_frame;

/* What one update did. */
typedef struct cr_frame_result {
  int has_field;         /* 1: the frame has a field (cr_view_field); 0: draw it undeformed */
  int keyframes_made;    /* keyframes deformed in this update */
  int side_violations;   /* of the newest keyframe made (0 when none was): always 0 by construction */
  int fold_overs;        /* likewise */
  size_t tiles;          /* the frame's tiles (cr_view_tile_count) */
  size_t tiles_drawn;    /* of those, in the view */
  size_t tiles_missing;  /* wanted tiles not available yet (loading) or failed */
  double update_ms;      /* wall milliseconds of the view's update (keyframes, blend, repair) */
} cr_frame_result;

/* The frame: acquires the tiles it wants (in the frustum within draw_radius_m, and within
 * deform_radius_m of the car), prefetches those along the route ahead, and updates the view
 * (occlusion_free_view.h). `result` may be NULL. The field, the tiles and the deformation of
 * cr_view_deform_* are this frame's until the next cr_view_update or cr_view_set_route_*.
 * Errors: CR_ERROR_ARGUMENT (null pointers, non-finite numbers, a viewport outside 1 .. 8192),
 * CR_ERROR_STATE (no route), CR_ERROR_DATA (a tile or keyframe failed: the frame is still usable,
 * *result is filled). */
CLEARROUTE_C_EXPORT cr_status cr_view_update(cr_view* view, const cr_frame* frame, cr_frame_result* result);

/* The frame's flattening field, ready to upload as an R32F texture: nx x ny float32 values,
 * row-major, row 0 the southernmost (north = y0), column 0 the westernmost (east = x0); value
 * (i, j) = values[j * nx + i] is phi at ENU (x0 + i * step, y0 + j * step) metres, over the
 * ORIGINAL horizontal positions; bilinear between samples, 0 outside the grid, values in [0, 1]
 * (0: the perspective position, 1: dropped onto the car's plane). It belongs to `camera` and to
 * the horizontal plane at plane_height_m. The reference of how it is applied is
 * cr_view_deform_positions (deform.h deformPoint; the GLSL of deform_shader.h). */
typedef struct cr_field {
  int nx, ny;            /* samples along east and north; 0 and 0 when the frame has no field */
  double x0, y0;         /* ENU metres of sample (0, 0) */
  double step;           /* sample spacing, metres */
  double plane_height_m; /* the car's horizontal plane, ENU up, metres */
  const float* values;   /* nx * ny values (NULL when none); borrowed until the next cr_view_update */
  cr_camera camera;      /* the frame's camera */
} cr_field;

/* The frame's field (nx = ny = 0 and values NULL when the frame has none).
 * Errors: CR_ERROR_ARGUMENT. */
CLEARROUTE_C_EXPORT cr_status cr_view_field(const cr_view* view, cr_field* out);

/* The frame's deformation applied to vertex_count vertices: in_xyz and out_xyz hold 3 floats per
 * vertex, ENU metres (original positions in, drawn positions out; they may be the same array).
 * Without a field the positions are copied. Errors: CR_ERROR_ARGUMENT (null pointers with
 * vertex_count > 0). */
CLEARROUTE_C_EXPORT cr_status cr_view_deform_positions(const cr_view* view, const float* in_xyz, float* out_xyz,
                                                       size_t vertex_count);

/* The frame's deformation applied to points draped on the terrain (the route, roads: deform.h
 * deformDraped, as the mesh under them is drawn), 3 doubles per point, ENU metres (they may be the
 * same array). Without a field the points are copied. Errors: CR_ERROR_ARGUMENT. */
CLEARROUTE_C_EXPORT cr_status cr_view_deform_draped(const cr_view* view, const double* in_enu, double* out_enu,
                                                    size_t point_count);

/* A decoded tile of the frame (tile.h TileMesh), borrowed until the next cr_view_update. */
typedef struct cr_tile {
  int x, y;                   /* its address in the tile grid (x east, y north, from 0) */
  int drawn;                  /* 1: in the frame's view; 0: wanted for the deformation only */
  size_t vertex_count;
  const float* positions;     /* 3 per vertex, ENU metres (deform them with cr_view_deform_positions) */
  const float* normals;       /* 3 per vertex, unit, ENU */
  const float* texcoords;     /* 2 per vertex, glTF convention (u right, v down the image) */
  size_t index_count;
  const uint32_t* indices;    /* 3 per triangle, counter-clockwise seen from above */
  size_t texture_png_bytes;
  const uint8_t* texture_png; /* the tile's base-colour texture, PNG bytes */
} cr_tile;

/* The number of the frame's tiles. Errors: CR_ERROR_ARGUMENT. */
CLEARROUTE_C_EXPORT cr_status cr_view_tile_count(const cr_view* view, size_t* count);

/* The frame's tile `index` (0 .. count - 1): the drawn ones first, nearest first. Errors:
 * CR_ERROR_ARGUMENT (null pointers, index out of range). */
CLEARROUTE_C_EXPORT cr_status cr_view_tile(const cr_view* view, size_t index, cr_tile* out);

#ifdef __cplusplus
}
#endif

#endif /* CLEARROUTE_CLEARROUTE_H */
