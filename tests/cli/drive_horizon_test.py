#!/usr/bin/env python3
"""clearroute-drive --horizon-m on the Andorra bake: the navigation view to the horizon with the
level-of-detail pyramid.

usage: drive_horizon_test.py DRIVE_EXE TILESET_DIR ROUTES_JSON SCRATCH

Route 1 (Encamp to Port d'Envalira) at one frame every 5 s, --mode both, the camera tilted 20
degrees (the lowest tilt, where the horizon is in view), with and without --horizon-m 100000:
  1. both drives run and exit 0, with no tile missing or rejected, the tile cache within its
     budget (the default 64 MiB) with coarse tiles in it;
  2. the near layer of every frame (the tiles it draws with the frame's camera) is the drive
     without the pyramid's drawn tiles, in the same order, and every frame's route visibility, in
     both views, and the summaries' are the same to the bit;
  3. the horizon drive draws coarse tiles (levels 1 and up) beyond the level-0 area, in the
     distant layer only, in most frames; none of its distant tiles reaches the deformation's
     field (nothing far away is displaced);
  4. no frame draws more surface triangles than the larger of the bound (1,000,000) and what the
     level-0 area alone needs (LevelSelection::levelZeroAreaTriangles: up to 8 level-0 tiles of
     131,072 and the coarse tiles beside them on this route), the selection's count is what is
     drawn, and the horizon drive draws more than the drive without it;
  5. where this machine has a GL renderer, a stretch drawn by --renderer gl to the horizon gives
     the GL drive without it the same route visibility, to the bit, and the CPU renderer's within
     1 percentage point (drive_gl_test.py's tolerance) in every frame and view (without a GL
     renderer this part is skipped, or fails under CI=true).
"""
import json
import os
import subprocess
import sys

from checks import andorra_route, fresh_directory, report

EXIT_NO_GL = 14
VISIBLE_PP_MAX = 1.0
TRIANGLE_BOUND = 1_000_000


def drive(exe, tiles, out, route, *extra):
    args = [exe, "--tiles", tiles, "--from-node", str(route["start"]["node"]), "--to-node", str(route["end"]["node"]),
            "--out", out, "--synchronous", "--no-video", "--no-frames", "--mode", "both", "--tilt", "20", *extra]
    run = subprocess.run(args, capture_output=True, text=True, timeout=1800)
    metrics = None
    if run.returncode == 0:
        with open(os.path.join(out, "metrics.json")) as f:
            metrics = json.load(f)
    return run, metrics


def fractions(m):
    return [(f["perspective"]["route_visible_fraction"], f["occlusion_free"]["route_visible_fraction"])
            for f in m["frames"]]


def near_tiles(frame):
    return frame["tile_names"][:frame["tiles_drawn"] - frame["distant_tiles_drawn"]]


def main() -> int:
    exe, tiles, routes_json, scratch = sys.argv[1:5]
    fresh_directory(scratch)
    route = andorra_route(routes_json, 0)
    checks = {}

    base_run, base = drive(exe, tiles, os.path.join(scratch, "radius"), route, "--fps", "0.2")
    run, horizon = drive(exe, tiles, os.path.join(scratch, "horizon"), route, "--fps", "0.2", "--horizon-m", "100000")
    problems = []
    for name, r, m in (("without --horizon-m", base_run, base), ("with --horizon-m", run, horizon)):
        if r.returncode != 0:
            problems.append(f"{name}: exit {r.returncode}: {r.stderr.strip()}")
        elif m["summary"]["frames_with_missing_tiles"] or m["summary"]["tile_errors"]:
            problems.append(f"{name}: {m['summary']['frames_with_missing_tiles']} frames with missing tiles, "
                            f"{m['summary']['tile_errors']} tile errors")
        elif m["cache"]["peak_bytes"] > m["cache"]["budget_bytes"]:
            problems.append(f"{name}: the cache held {m['cache']['peak_bytes']} bytes, over its budget of "
                            f"{m['cache']['budget_bytes']}")
    checks["both drives run, the cache within its budget"] = problems
    if problems:
        return report(checks)
    print(run.stdout.strip())
    c = horizon["cache"]
    print(f"cache to the horizon: peak {c['peak_bytes'] / 2**20:.1f} of {c['budget_bytes'] / 2**20:.0f} MiB, "
          f"{c['misses']} loads, {c['evictions']} evictions (without: {base['cache']['misses']} loads, "
          f"{base['cache']['evictions']} evictions)")

    problems = []
    if len(base["frames"]) != len(horizon["frames"]):
        problems.append(f"{len(base['frames'])} frames without the horizon, {len(horizon['frames'])} with it")
    for fb, fh in zip(base["frames"], horizon["frames"]):
        if near_tiles(fh) != fb["tile_names"]:
            problems.append(f"frame {fb['index']}: near layer {near_tiles(fh)}, without the horizon {fb['tile_names']}")
    for k, (a, b) in enumerate(zip(fractions(base), fractions(horizon))):
        if a != b:
            problems.append(f"frame {k}: route visible (perspective, occlusion-free) {a} without the horizon, {b} with it")
    for view in ("perspective", "occlusion_free"):
        for key in ("route_visible_fraction_mean", "route_visible_fraction_min"):
            if base["summary"][view][key] != horizon["summary"][view][key]:
                problems.append(f"summary {view} {key}: {base['summary'][view][key]} against {horizon['summary'][view][key]}")
    p, n = horizon["summary"]["perspective"], horizon["summary"]["occlusion_free"]
    print(f"{len(horizon['frames'])} frames: route visible, perspective mean {p['route_visible_fraction_mean']:.4f}, "
          f"occlusion-free mean {n['route_visible_fraction_mean']:.4f}, the same with and without the horizon")
    checks["the near layer and the route visibility are the drive's without the pyramid"] = problems

    problems = []
    frames = horizon["frames"]
    with_coarse = sum(1 for f in frames if f["coarse_tiles_drawn"] > 0)
    for f in frames:
        coarse_near = [t for t in near_tiles(f) if not t.startswith("0/")]
        if coarse_near:
            problems.append(f"frame {f['index']}: coarse tiles {coarse_near} in the near layer")
        if f["distant_tiles_in_field"]:
            problems.append(f"frame {f['index']}: {f['distant_tiles_in_field']} distant tiles reach the field")
        if f["coarse_tiles_drawn"] and not f["skirt_triangles_drawn"]:
            problems.append(f"frame {f['index']}: coarse tiles drawn without their skirts")
    if with_coarse < len(frames) // 2:
        problems.append(f"only {with_coarse} of {len(frames)} frames draw coarse tiles")
    levels = sorted({int(t.split("/")[0]) for f in frames for t in f["tile_names"]})
    print(f"{with_coarse} of {len(frames)} frames draw coarse tiles (levels {levels}), "
          f"{max(f['distant_tiles_drawn'] for f in frames)} distant tiles at most")
    checks["coarse tiles beyond the level-0 area, in the distant layer, outside the field"] = problems

    problems = []
    most = max(f["triangles_drawn"] for f in frames)
    most_base = max(f["triangles_drawn"] for f in base["frames"])
    over = 0
    for f in frames:
        s = f["selection"]
        if s is None or s["triangles"] != f["triangles_drawn"]:
            problems.append(f"frame {f['index']}: selection {s}, {f['triangles_drawn']} triangles drawn")
            continue
        # selectLevels' bound: the triangle bound, or what the level-0 area alone needs.
        if f["triangles_drawn"] > max(TRIANGLE_BOUND, s["level_zero_area_triangles"]):
            problems.append(f"frame {f['index']}: {f['triangles_drawn']} triangles, more than {TRIANGLE_BOUND} and the "
                            f"level-0 area's {s['level_zero_area_triangles']}")
        over += f["triangles_drawn"] > TRIANGLE_BOUND
    if not most > most_base:
        problems.append(f"the horizon drive draws at most {most} triangles, no more than without it ({most_base})")
    print(f"triangles a frame: at most {most} to the horizon (bound {TRIANGLE_BOUND}; {over} frames over it, where the "
          f"level-0 area alone needs more), {most_base} within 8 km")
    checks["the triangle bound holds"] = problems

    # 5. The GL renderer to the horizon on a stretch, against the CPU renderer's.
    stretch = ("--start-m", "17000", "--end-m", "19000", "--fps", "0.2")
    gl_run, gl = drive(exe, tiles, os.path.join(scratch, "gl"), route, *stretch, "--horizon-m", "100000",
                       "--renderer", "gl")
    if gl_run.returncode == EXIT_NO_GL:
        if os.environ.get("CI") == "true":
            checks["the GL renderer to the horizon"] = [f"no GL renderer (CI=true): {gl_run.stderr.strip()}"]
        else:
            print(f"no GL renderer on this machine, skipping its check: {gl_run.stderr.strip()}")
        return report(checks)
    gl_base_run, gl_base = drive(exe, tiles, os.path.join(scratch, "gl_radius"), route, *stretch, "--renderer", "gl")
    cpu_run, cpu = drive(exe, tiles, os.path.join(scratch, "cpu"), route, *stretch, "--horizon-m", "100000")
    problems = []
    runs = {"gl": gl_run, "gl without the horizon": gl_base_run, "cpu": cpu_run}
    for name, r in runs.items():
        if r.returncode != 0:
            problems.append(f"{name}: exit {r.returncode}: {r.stderr.strip()}")
    if not problems:
        if not any(f["coarse_tiles_drawn"] for f in gl["frames"]):
            problems.append("the GL stretch draws no coarse tile")
        if fractions(gl) != fractions(gl_base):
            problems.append(f"route visible on GL {fractions(gl)} to the horizon, {fractions(gl_base)} without it")
        worst = 0.0
        for k, (a, b) in enumerate(zip(fractions(gl), fractions(cpu))):
            for x, y in zip(a, b):
                if (x is None) != (y is None):
                    problems.append(f"frame {k}: GL {x}, CPU {y}")
                elif x is not None:
                    worst = max(worst, 100 * abs(x - y))
        if worst > VISIBLE_PP_MAX:
            problems.append(f"GL and CPU route visibility {worst:.2f} pp apart")
        print(f"GL to the horizon on {gl['summary']['gl_device']}: {len(gl['frames'])} frames, the GL drive's route "
              f"visibility without the horizon, at most {worst:.2f} pp from the CPU's")
    checks["the GL renderer to the horizon"] = problems
    return report(checks)


if __name__ == "__main__":
    sys.exit(main())
