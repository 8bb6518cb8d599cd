#!/usr/bin/env python3
"""clearroute-drive --renderer gl on the Andorra bake: a drive drawn and measured on the GL path.

usage: drive_gl_test.py DRIVE_EXE TILESET_DIR ROUTES_JSON SCRATCH

Checks:
  1. where no EGL display can be had (no EGL vendor library), --renderer gl is one line on stderr
     and exit 14, with nothing written; then, unless this machine has no GL renderer at all
     (skipped, or failed under CI=true), ...
  2. a stretch of route 1 (8 to 9 km, 2 frames a second, --mode both, GLB snapshots) on either
     renderer: the same frames, route-visible fractions within 1 percentage point in every frame
     and view, metrics.json naming the renderer and the GL device, and
     the snapshots (deformed on the host for them) byte for byte the CPU run's;
  3. the whole of route 1 on the GL path at one frame per second (the full 10 fps drive is
     measured once for the README): the occlusion-free view's acceptance as on the CPU path (mean
     >= 99 %, every frame >= 95 %, no side violations or fold-overs, jitter at most 1.5 times the
     perspective's, never below the perspective view).
"""
import filecmp
import json
import os
import subprocess
import sys

from checks import andorra_route, fresh_directory, occlusion_free_problems, report

EXIT_NO_GL = 14
VISIBLE_PP_MAX = 1.0


def drive(exe, tiles, out, route, *extra, env=None):
    args = [exe, "--tiles", tiles, "--from-node", str(route["start"]["node"]), "--to-node", str(route["end"]["node"]),
            "--out", out, "--synchronous", "--no-video", "--mode", "both", *extra]
    return subprocess.run(args, capture_output=True, text=True, timeout=3600, env=env)


def metrics(out):
    with open(os.path.join(out, "metrics.json")) as f:
        return json.load(f)


def main() -> int:
    exe, tiles, routes_json, scratch = sys.argv[1:5]
    fresh_directory(scratch)
    route = andorra_route(routes_json, 0)
    checks = {}

    # 1. No EGL display: glvnd finds no vendor library.
    out = os.path.join(scratch, "no_egl")
    run = drive(exe, tiles, out, route, "--renderer", "gl", "--max-frames", "2",
                env={**os.environ, "__EGL_VENDOR_LIBRARY_FILENAMES": os.path.join(scratch, "no-such-vendor.json")})
    problems = []
    if run.returncode != EXIT_NO_GL:
        problems.append(f"exit {run.returncode}, expected {EXIT_NO_GL}: {run.stderr.strip()}")
    lines = run.stderr.strip().splitlines()
    if len(lines) != 1 or "--renderer gl" not in lines[0] or "EGL" not in lines[0]:
        problems.append(f"expected one line naming --renderer gl and EGL, got {lines}")
    if os.path.exists(out):
        problems.append(f"{out} was written")
    checks["no EGL display: exit 14, one line, nothing written"] = problems

    # 2. The same stretch on both renderers.
    stretch = ("--start-m", "8000", "--end-m", "9000", "--fps", "2", "--export-glb-every", "20")
    cpu_out, gl_out = os.path.join(scratch, "cpu"), os.path.join(scratch, "gl")
    run = drive(exe, tiles, gl_out, route, *stretch, "--renderer", "gl")
    if run.returncode == EXIT_NO_GL:
        if os.environ.get("CI") == "true":
            print(f"no GL renderer (CI=true): {run.stderr.strip()}", file=sys.stderr)
            return 1
        print(f"no GL renderer on this machine, skipping: {run.stderr.strip()}")
        return 77
    problems = []
    if run.returncode != 0:
        problems.append(f"--renderer gl failed ({run.returncode}): {run.stderr.strip()}")
    cpu_run = drive(exe, tiles, cpu_out, route, *stretch)
    if cpu_run.returncode != 0:
        problems.append(f"--renderer cpu failed ({cpu_run.returncode}): {cpu_run.stderr.strip()}")
    if not problems:
        print(run.stdout.strip())
        g, c = metrics(gl_out), metrics(cpu_out)
        if g["summary"].get("renderer") != "gl" or not g["summary"].get("gl_device"):
            problems.append(f"metrics.json does not name the GL renderer: {g['summary'].get('renderer')}")
        if c["summary"].get("renderer") != "cpu":
            problems.append(f"the CPU run's metrics.json says renderer {c['summary'].get('renderer')}")
        if len(g["frames"]) != len(c["frames"]):
            problems.append(f"{len(g['frames'])} GL frames, {len(c['frames'])} CPU frames")
        worst = 0.0
        for fg, fc in zip(g["frames"], c["frames"]):
            for view in ("perspective", "occlusion_free"):
                a, b = fg[view], fc[view]
                if a["route_visible_fraction"] is None or b["route_visible_fraction"] is None:
                    if a["route_visible_fraction"] != b["route_visible_fraction"]:
                        problems.append(f"frame {fg['index']} {view}: GL {a['route_visible_fraction']}, "
                                        f"CPU {b['route_visible_fraction']}")
                    continue
                pp = 100 * abs(a["route_visible_fraction"] - b["route_visible_fraction"])
                worst = max(worst, pp)
                if pp > VISIBLE_PP_MAX or a["route_samples"] != b["route_samples"]:
                    problems.append(f"frame {fg['index']} {view}: GL {a['route_visible_fraction']:.4f} of "
                                    f"{a['route_samples']}, CPU {b['route_visible_fraction']:.4f} of {b['route_samples']}")
        print(f"{len(g['frames'])} frames on both renderers: route-visible fractions at most {worst:.2f} pp apart")
        glbs = sorted(os.listdir(os.path.join(cpu_out, "glb")))
        same = filecmp.cmpfiles(os.path.join(cpu_out, "glb"), os.path.join(gl_out, "glb"), glbs, shallow=False)[0]
        if not glbs or len(same) != len(glbs):
            problems.append(f"GLB snapshots: {len(same)} of {len(glbs)} equal to the CPU run's")
    checks["a stretch of route 1 on both renderers"] = problems

    # 3. The whole route on the GL path, one frame per second.
    out = os.path.join(scratch, "route1")
    run = drive(exe, tiles, out, route, "--fps", "1", "--no-frames", "--renderer", "gl")
    problems = []
    if run.returncode != 0:
        problems.append(f"failed ({run.returncode}): {run.stderr.strip()}")
    else:
        m = metrics(out)
        p, n = m["summary"]["perspective"], m["summary"]["occlusion_free"]
        print(f"route 1 on the GL path: {m['summary']['frames']} frames; perspective mean "
              f"{p['route_visible_fraction_mean']:.4f} min {p['route_visible_fraction_min']:.4f}; occlusion-free mean "
              f"{n['route_visible_fraction_mean']:.4f} min {n['route_visible_fraction_min']:.4f}; jitter "
              f"{n['jitter_px_median']:.4f} px vs {p['jitter_px_median']:.4f} px")
        problems += occlusion_free_problems(m, "route 1, GL")
        if m["summary"].get("renderer") != "gl":
            problems.append("not drawn on the GL renderer")
    checks["route 1 on the GL path at 1 fps: the occlusion-free acceptance"] = problems
    return report(checks)


if __name__ == "__main__":
    sys.exit(main())
