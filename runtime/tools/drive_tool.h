// clearroute-drive: drives a route over a baked tileset like a head unit would, renders every
// frame with the reference renderer and measures how much of the route ahead the terrain hides,
// in the ordinary perspective view, in the occlusion-free view of Takahashi et al. 2006
// (deform.h), or both side by side.
// The library half of the tool (drive_main.cpp is the command line), so tests can call it.
//
// A drive tells the truth about what it could not measure: a view that drew no terrain, or had no
// route sample on screen, has an unknown route visibility (null in metrics.json), and frames with
// tiles missing are left out of the means and minima; a drive where too many frames drew no
// terrain, or tiles were rejected, writes its outputs and reports problems (exit code 13, cli::ExitCode::UntrustedDrive).
#pragma once

#include "drive_report.h"

#include <clearroute/camera.h>
#include <clearroute/deform.h>
#include <clearroute/drive.h>
#include <clearroute/route_match.h>
#include <clearroute/tile_cache.h>
#include <clearroute/visibility.h>

#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

namespace clearroute::tools {

/// The route: a head unit's own route file (GeoJSON LineString or GPX, route_file.h), matched to
/// the baked roads (route_match.h); or WGS84 points snapped to the nearest road node (at most
/// SnapOptions::maxDistanceM away) and routed on the graph; or node ids.
struct RouteEnds {
  std::filesystem::path routeFile;
  std::optional<Geodetic> fromPoint, toPoint;
  std::int64_t fromNode = 0, toNode = 0;
  SnapOptions snap;    ///< how far --from/--to may lie from a road node
  MatchOptions match;  ///< how a route file is matched to the roads
};

/// Which views a drive renders and measures. Both: the perspective view on the left of each frame
/// and the occlusion-free one on the right. (NonPerspective is the occlusion-free view.)
enum class DriveMode { Perspective, NonPerspective, Both };

/// Which deformation solvers run. Landmarks: Takahashi et al. 2006 (deform.h), the views of
/// DriveMode. Variational: also every variationalEvery-th frame solved with Degener & Klein 2009
/// (panorama.h, drive_variational.h), to compare the two on the same drive: seconds per frame,
/// so only a few frames.
enum class DriveSolver { Landmarks, Variational };

/// Which renderer draws and measures the views. Cpu: the reference renderer (render.h), the
/// deformation applied to the vertices on the host (deformPositions). Gl: the OpenGL ES 3.0
/// renderer (gl_renderer.h, drive_gl.h), the deformation applied by the reference vertex shader;
/// the same scene, the same metric on its depth buffer.
enum class DriveRenderer { Cpu, Gl };

class DriveGl;

struct DriveToolOptions {
  std::string tiles;                 ///< a tileset directory, or an http(s) URL of one
  RouteEnds ends;
  std::filesystem::path outDir;
  DriveMode mode = DriveMode::Perspective;
  NavCameraOptions camera;           ///< Takahashi 2006 Sec. 3.1 navigation camera, 640 x 480
  DriveOptions drive;                ///< 50 km/h, 10 frames per second
  VisibilityOptions visibility;      ///< every 10 m up to 3 km ahead
  DeformOptions deform;              ///< the occlusion-free deformation (Takahashi 2006 Sec. 4.4 to 7)
  TileCacheOptions cache;            ///< 64 MB head-unit budget
  double viewRadiusM = 8000;         ///< level-0 tiles within this distance of the car (and in the frustum) are drawn
  /// To the horizon with the pyramid (--horizon-m): horizon.horizonM > viewRadiusM draws coarser
  /// tiles beyond the level-0 area (viewRadiusM, at least the deformation's radius) out to it, by
  /// screen-space error within horizon.levels.maxTriangles (frameTiles, tile_cache.h). Off (0) by
  /// default: it draws more than the default radius (README, "The navigation view to the horizon").
  HorizonOptions horizon;
  /// Tiles within prefetchRadiusM of the next prefetchAheadM of route are loaded in the background:
  /// the stretch the car reaches in ~4 minutes at 50 km/h, about one tile ahead.
  double prefetchAheadM = 3000, prefetchRadiusM = 2000;
  int maxFrames = -1;                ///< stop after this many frames (-1: the whole route)
  bool writeFrames = true;           ///< frames/NNNNN.png
  /// Labels (view, visible fraction, frame, km) and the hidden route's dashed ghost in the frames;
  /// false: the bare rendering (--no-labels; the web player's test compares pixels with it).
  bool annotateFrames = true;
  bool writeVideo = true;            ///< drive.mp4 when ffmpeg is installed
  /// Every K-th frame (K > 0) the drawn terrain (deformed in the occlusion-free modes), the route
  /// ahead as a LINES primitive and the frame's camera go to glb/NNNNN.glb. 0: never.
  int exportGlbEvery = 0;
  DriveSolver solver = DriveSolver::Landmarks;
  DriveRenderer renderer = DriveRenderer::Cpu;
  /// Non-empty: also write the drive as a static web page there (drive_web.h): the tiles, every
  /// frame's camera and field, the metrics and a WebGL2 player running the same shader.
  std::filesystem::path exportWebDir;
  int variationalEvery = 100;        ///< with DriveSolver::Variational: every K-th frame (K > 0)
  /// Terrain vertices tracked for the temporal jitter metric: every jitterStride-th vertex of each
  /// drawn tile within the deformation radius and on screen (a prime, so it does not alias the grid).
  int jitterStride = 61;
  /// A drive where more than this share of the frames drew no terrain in a view cannot say how
  /// much of the route the terrain hid: it is reported as a problem (exit code 13, cli::ExitCode::UntrustedDrive). 5 %:
  /// an asynchronous start on a cold cache leaves the first frame or two empty (2 of the demo's
  /// 1,700), a tileset that does not cover the route leaves whole stretches empty.
  double maxNoTerrainShare = 0.05;
  ReportOptions report;  ///< report.html: how many stills, how far apart the worst frames lie
};

/// What one view measured over the drive.
struct ModeSummary {
  bool present = false;
  /// Route visible fraction over the measured frames: those with the view's visibility known and
  /// no tile missing. Empty when no frame was measured.
  std::optional<double> visibleMean, visibleMin;
  int framesMeasured = 0;        ///< frames in the mean and minimum
  int framesUnknown = 0;         ///< frames whose visibility is unknown: no terrain drawn, or no route sample on screen
  int framesWithoutTerrain = 0;  ///< of those, the frames that drew no terrain
  double jitterMedianPx = 0;   ///< median over frames of the per-frame jitter (pixels)
  int sideViolationsMax = 0, foldOversMax = 0;  ///< occlusion-free only: worst frame
  double deformMsMedian = 0;                    ///< occlusion-free only: all four steps per frame, ms
};

/// The variational frames of a drive (DriveSolver::Variational).
struct VariationalSummary {
  int every = 0;  ///< every K-th frame was solved (0: the variational solver did not run)
  int frames = 0, failed = 0;
  double visibleMean = 0, visibleMin = 1;  ///< route visible fraction over the variational frames
  double solveMsMedian = 0;
};

struct DriveSummary {
  int frames = 0;
  double routeLengthM = 0;
  double lookAheadM = 0;  ///< the route ahead the fractions are of, metres
  /// The main view's (occlusion-free when it was rendered, else perspective) route visibility.
  std::optional<double> visibleMean, visibleMin;
  ModeSummary perspective, occlusionFree;
  VariationalSummary variational;
  int framesWithMissingTiles = 0;
  int framesWithoutTerrain = 0;  ///< frames where a drawn view had no terrain on screen
  int errors = 0;          ///< tile errors reported (rejected tiles: corrupt, unreadable, missing from the tileset)
  std::string firstError;  ///< the first of them
  std::vector<std::string> warnings;  ///< e.g. stretches of a route file with no baked road
  /// Why the measurements cannot be trusted (untrustedDriveProblems); empty when they can.
  std::vector<std::string> problems;
  std::string glDevice;  ///< DriveRenderer::Gl: what it ran on (DriveGl::deviceLine)
  std::filesystem::path metrics, report, video, web;
};

/// The drive's problems: more than maxNoTerrainShare of its frames drew no terrain, or any tile
/// was rejected (tileErrors > 0; firstTileError is quoted). One sentence each; empty: none. Pure.
std::vector<std::string> untrustedDriveProblems(int frames, int framesWithoutTerrain, double maxNoTerrainShare,
                                                int tileErrors, const std::string& firstTileError);

/// The drive's one-paragraph summary, as the tool prints it and the report shows it: each view's
/// mean and worst route visibility, what was left out and why.
std::string summaryParagraph(const DriveSummary& summary);

/// Runs the drive and writes frames/, metrics.json, report.html (and drive.mp4, glb/, the web
/// page). Never
/// throws for bad data: a route or tileset that cannot be used comes back as errors; a drive that
/// ran but could not measure comes back with DriveSummary::problems. With DriveRenderer::Gl it draws on `gl` (opened here
/// when null: DriveGl::open's errors).
Result<DriveSummary> runDrive(const DriveToolOptions& options, DriveGl* gl = nullptr);

}  // namespace clearroute::tools
