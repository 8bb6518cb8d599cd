#!/usr/bin/env python3
"""clearroute-drive on the Andorra bake (the ctest fixture, baked with roads).

usage: drive_test.py DRIVE_EXE TILESET_DIR ROUTES_JSON SCRATCH

Checks, on route 1 (Encamp to Port d'Envalira):
  1. a whole drive (1 frame per second) keeps the tile cache within its budget and writes
     metrics.json with the documented fields, report.html, and frames; its summary agrees with
     its frames and it exits 0;
  2. the drive is deterministic: two runs give identical metrics (timings aside); report.html
     agrees with metrics.json (axes, toggle, worst frames one per stretch, embedded labelled
     stills) and the written frames carry their labels and the ghost of the hidden route;
  3. the same drive served over HTTP from a local server on loopback gives the same metrics;
  4. a truncated tile that part of the drive needs gives reported errors and missing tiles, not a
     crash: the frames missing it are left out of the means (which are the other frames') and
     marked in the report, and the drive writes everything, then exits 13;
  5. with every tile of the first frame deleted, the deleted tiles are reported, the frames that
     draw no terrain report their route visibility as unknown (null), not 100 %, and the drive
     exits 13;
  6. an asynchronous start on a cold cache (as a head unit starts): whatever the loader's timing,
     the frames that drew no terrain are unknown and counted, and the exit status follows the
     stated share (summary.max_no_terrain_share).
"""
import json
import os
import shutil
import socket
import subprocess
import sys
import time
import urllib.request

from checks import EXIT_UNTRUSTED_DRIVE, frame_image_problems, report, report_problems, summary_problems, worst_frames


def strip_timings(metrics):
    """The metrics without wall-clock times (keys timings_ms, *_ms, *_ms_median), at any depth."""
    if isinstance(metrics, dict):
        return {k: strip_timings(v) for k, v in metrics.items()
                if not (k.startswith("timings_ms") or k.endswith("_ms") or k.endswith("_ms_median"))}
    if isinstance(metrics, list):
        return [strip_timings(v) for v in metrics]
    return metrics


def drive(exe, tiles, out, route, *extra, expect=(0,), synchronous=True):
    """Runs the drive; returns (metrics, stdout, exit status). An exit status outside `expect` is a failure."""
    args = [exe, "--tiles", tiles, "--from-node", str(route["start"]["node"]), "--to-node", str(route["end"]["node"]),
            "--out", out, "--no-video", *(["--synchronous"] if synchronous else []), *extra]
    run = subprocess.run(args, capture_output=True, text=True, timeout=1800)
    if run.returncode not in expect:
        raise RuntimeError(f"clearroute-drive exited {run.returncode}, expected {expect}: {run.stderr.strip()}")
    with open(os.path.join(out, "metrics.json")) as f:
        return json.load(f), run.stdout, run.returncode


def main() -> int:
    exe, tiles, routes_json, scratch = sys.argv[1:5]
    shutil.rmtree(scratch, ignore_errors=True)
    os.makedirs(scratch)
    route = json.load(open(routes_json))["routes"][0]
    checks = {}

    # 1. A whole drive at one frame per second, with a small cache budget to exercise eviction.
    budget_mb = 16
    whole, summary, code = drive(exe, tiles, os.path.join(scratch, "whole"), route, "--fps", "1", "--no-frames",
                                 "--cache-mb", str(budget_mb))
    s, c = whole["summary"], whole["cache"]
    problems = []
    if c["peak_bytes"] > budget_mb << 20:
        problems.append(f"cache peak {c['peak_bytes']} over its budget {budget_mb << 20}")
    if c["evictions"] == 0:
        problems.append("no evictions: the budget was not exercised")
    for key in ("route_visible_fraction_mean", "route_visible_fraction_min", "frames", "route_length_m"):
        if key not in s:
            problems.append(f"summary.{key} missing")
    f0 = whole["frames"][0]
    for key in ("route_visible_fraction", "hidden_stretches", "timings_ms", "camera"):
        if key not in f0:
            problems.append(f"frames[0].{key} missing")
    for key in ("cull", "decode_wait", "render", "metrics"):
        if key not in f0.get("timings_ms", {}):
            problems.append(f"frames[0].timings_ms.{key} missing")
    if abs(s["route_length_m"] - route["length_km"] * 1000) > 0.02 * route["length_km"] * 1000:
        problems.append(f"route length {s['route_length_m']} vs {route['length_km']} km")
    if not (0 < s["route_visible_fraction_min"] <= s["route_visible_fraction_mean"] < 1):
        problems.append(f"visibility on this valley route should be partial: {s}")
    if s["frames_with_missing_tiles"] != 0 or s["tile_errors"] != 0 or s["frames_without_terrain"] != 0:
        problems.append(f"tiles missing or failing on a good tileset: {s}")
    if s["frames_measured"] != s["frames"] or s["problems"]:
        problems.append(f"{s['frames_measured']} of {s['frames']} frames measured, problems {s['problems']}")
    problems += summary_problems(whole, code)
    print(summary.strip())
    print(f"whole drive: {s['frames']} frames, visible mean {s['route_visible_fraction_mean']:.3f} "
          f"min {s['route_visible_fraction_min']:.3f}, cache peak {c['peak_bytes'] / 2**20:.1f} MB of {budget_mb} MB, "
          f"{c['evictions']} evictions")
    checks["whole drive within budget"] = problems

    # 2. Determinism, on the first 2 km with frames written.
    part = ("--end-m", "2000", "--fps", "2")
    a, _, code = drive(exe, tiles, os.path.join(scratch, "a"), route, *part)
    b, _, _ = drive(exe, tiles, os.path.join(scratch, "b"), route, *part)
    a, b = strip_timings(a), strip_timings(b)
    checks["deterministic"] = [] if a == b else ["two runs gave different metrics"]
    for name in ("report.html", "frames/00000.png"):
        if not os.path.exists(os.path.join(scratch, "a", name)):
            checks["deterministic"].append(f"{name} not written")
    problems = summary_problems(a, code) + report_problems(os.path.join(scratch, "a", "report.html"), a, stills=True)
    # The frames of the two worst stretches and the first: labelled, with the ghost where the terrain hid the route.
    for i in worst_frames(a["frames"], "perspective", 2, 500) + [0]:
        problems += frame_image_problems(os.path.join(scratch, "a", "frames", f"{i:05d}.png"), a["frames"][i],
                                         ["perspective"])
    checks["report and frames"] = problems

    # 3. Over HTTP from a server on loopback.
    sock = socket.socket()
    sock.bind(("127.0.0.1", 0))
    port = sock.getsockname()[1]
    sock.close()
    server = subprocess.Popen([sys.executable, "-m", "http.server", "--bind", "127.0.0.1", str(port), "--directory", tiles],
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        url = f"http://127.0.0.1:{port}"
        for _ in range(100):
            try:
                urllib.request.urlopen(url + "/tileset.json", timeout=1).read()
                break
            except OSError:
                time.sleep(0.1)
        h, _, _ = drive(exe, url, os.path.join(scratch, "http"), route, *part, "--no-frames")
        checks["http equals disk"] = [] if strip_timings(h) == a else ["metrics over HTTP differ from disk"]
    finally:
        server.terminate()
        server.wait(timeout=10)

    # 4. A damaged copy: truncate the tile the fewest frames of the stretch draw, so the others
    # are measured.
    first = a["frames"][0]["tile_names"]
    wanted = {}
    for f in a["frames"]:
        for t in f["tile_names"]:
            wanted[t] = wanted.get(t, 0) + 1
    victim = min(sorted(wanted), key=lambda t: wanted[t])
    damaged = os.path.join(scratch, "damaged_tiles")
    shutil.copytree(tiles, damaged)
    with open(os.path.join(damaged, "tiles", victim + ".glb"), "r+b") as f:
        f.truncate(1000)
    out = os.path.join(scratch, "damaged")
    d, _, code = drive(exe, damaged, out, route, *part, "--no-frames", expect=(EXIT_UNTRUSTED_DRIVE,))
    ds = d["summary"]
    problems = summary_problems(d, code) + report_problems(os.path.join(out, "report.html"), d, stills=False)
    if ds["tile_errors"] == 0 or not any("tile error" in p for p in ds["problems"]):
        problems.append(f"no tile errors reported: {ds['problems']}")
    if ds["frames_with_missing_tiles"] == 0:
        problems.append("no frame reports missing tiles")
    if ds["frames"] != a["summary"]["frames"]:
        problems.append("the damaged drive did not complete")
    if not 0 < ds["frames_measured"] < ds["frames"]:
        problems.append(f"{ds['frames_measured']} of {ds['frames']} frames measured: expected those without {victim}")
    print(f"truncated tile {victim}: {ds['frames_with_missing_tiles']} of {ds['frames']} frames with tiles missing, "
          f"{ds['frames_measured']} measured; exit {code}")
    checks["damaged tile reported, its frames left out, exit 13"] = problems

    # 5. No terrain at all where the drive starts: every tile the first frame draws deleted.
    bare = os.path.join(scratch, "bare_tiles")
    shutil.copytree(tiles, bare)
    for t in first:
        os.remove(os.path.join(bare, "tiles", t + ".glb"))
    out = os.path.join(scratch, "bare")
    e, _, code = drive(exe, bare, out, route, "--end-m", "300", "--fps", "2", expect=(EXIT_UNTRUSTED_DRIVE,))
    es, f0 = e["summary"], e["frames"][0]
    problems = summary_problems(e, code) + report_problems(os.path.join(out, "report.html"), e, stills=True)
    if es["tile_errors"] == 0 or not any(t in es["problems"][-1] for t in first):
        problems.append(f"the deleted tiles are not reported: {es['problems']}")
    if f0["route_visible_fraction"] is not None or f0["perspective"]["terrain_drawn"] or f0["tiles_drawn"] != 0:
        problems.append(f"frame 0 drew no tile but reports {f0['route_visible_fraction']}")
    if es["frames_without_terrain"] == 0 or not any("drew no terrain" in p for p in es["problems"]):
        problems.append(f"frames without terrain not counted or not a problem: {es}")
    problems += frame_image_problems(os.path.join(out, "frames", "00000.png"), f0, ["perspective"])
    print(f"no terrain: {es['frames_without_terrain']} of {es['frames']} frames drew no terrain; mean "
          f"{es['route_visible_fraction_mean']}; exit {code}")
    checks["deleted tiles, no terrain: visibility unknown, exit 13"] = problems

    # 6. An asynchronous start on a cold cache: the first frames may draw nothing while tiles load.
    out = os.path.join(scratch, "async")
    g, _, code = drive(exe, tiles, out, route, "--max-frames", "40", "--no-frames", synchronous=False,
                       expect=(0, EXIT_UNTRUSTED_DRIVE))
    print(f"asynchronous start: {g['summary']['frames_without_terrain']} of 40 frames drew no terrain, "
          f"{g['summary']['frames_with_missing_tiles']} had tiles missing; exit {code}")
    checks["asynchronous start: empty frames unknown and counted"] = summary_problems(g, code) + report_problems(
        os.path.join(out, "report.html"), g, stills=False)

    return report(checks)


if __name__ == "__main__":
    sys.exit(main())
