#!/usr/bin/env python3
"""clearroute-drive on the Andorra bake (the ctest fixture, baked with roads).

usage: drive_test.py DRIVE_EXE TILESET_DIR ROUTES_JSON SCRATCH

Checks, on route 1 (Encamp to Port d'Envalira):
  1. a whole drive (1 frame per second) keeps the tile cache within its budget and writes
     metrics.json with the documented fields, report.html, and frames;
  2. the drive is deterministic: two runs give identical metrics (timings aside);
  3. the same drive served over HTTP from a local server on loopback gives the same metrics;
  4. a truncated and a deleted tile on the way give reported errors and missing tiles, not a crash.
"""
import json
import os
import shutil
import socket
import subprocess
import sys
import time
import urllib.request

from checks import report


def strip_timings(metrics):
    """The metrics without wall-clock times (keys timings_ms, *_ms, *_ms_median), at any depth."""
    if isinstance(metrics, dict):
        return {k: strip_timings(v) for k, v in metrics.items()
                if not (k.startswith("timings_ms") or k.endswith("_ms") or k.endswith("_ms_median"))}
    if isinstance(metrics, list):
        return [strip_timings(v) for v in metrics]
    return metrics


def drive(exe, tiles, out, route, *extra):
    args = [exe, "--tiles", tiles, "--from-node", str(route["start"]["node"]), "--to-node", str(route["end"]["node"]),
            "--out", out, "--synchronous", "--no-video", *extra]
    run = subprocess.run(args, capture_output=True, text=True, timeout=1800)
    if run.returncode != 0:
        raise RuntimeError(f"clearroute-drive failed ({run.returncode}): {run.stderr.strip()}")
    with open(os.path.join(out, "metrics.json")) as f:
        return json.load(f), run.stdout


def main() -> int:
    exe, tiles, routes_json, scratch = sys.argv[1:5]
    shutil.rmtree(scratch, ignore_errors=True)
    os.makedirs(scratch)
    route = json.load(open(routes_json))["routes"][0]
    checks = {}

    # 1. A whole drive at one frame per second, with a small cache budget to exercise eviction.
    budget_mb = 16
    whole, summary = drive(exe, tiles, os.path.join(scratch, "whole"), route, "--fps", "1", "--no-frames",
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
    if s["frames_with_missing_tiles"] != 0 or s["tile_errors"] != 0:
        problems.append(f"tiles missing or failing on a good tileset: {s}")
    print(summary.strip())
    print(f"whole drive: {s['frames']} frames, visible mean {s['route_visible_fraction_mean']:.3f} "
          f"min {s['route_visible_fraction_min']:.3f}, cache peak {c['peak_bytes'] / 2**20:.1f} MB of {budget_mb} MB, "
          f"{c['evictions']} evictions")
    checks["whole drive within budget"] = problems

    # 2. Determinism, on the first 2 km with frames written.
    part = ("--end-m", "2000", "--fps", "2")
    a, _ = drive(exe, tiles, os.path.join(scratch, "a"), route, *part)
    b, _ = drive(exe, tiles, os.path.join(scratch, "b"), route, *part)
    a, b = strip_timings(a), strip_timings(b)
    checks["deterministic"] = [] if a == b else ["two runs gave different metrics"]
    for name in ("report.html", "frames/00000.png"):
        if not os.path.exists(os.path.join(scratch, "a", name)):
            checks["deterministic"].append(f"{name} not written")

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
        h, _ = drive(exe, url, os.path.join(scratch, "http"), route, *part, "--no-frames")
        checks["http equals disk"] = [] if strip_timings(h) == a else ["metrics over HTTP differ from disk"]
    finally:
        server.terminate()
        server.wait(timeout=10)

    # 4. A damaged copy: truncate one tile and delete another that the drive needs.
    damaged = os.path.join(scratch, "damaged_tiles")
    shutil.copytree(tiles, damaged)
    # Two of the tiles the first frame draws, so every later frame of the stretch wants them too.
    victims = a["frames"][0]["tile_names"][:2]
    with open(os.path.join(damaged, "tiles", victims[0] + ".glb"), "r+b") as f:
        f.truncate(1000)
    os.remove(os.path.join(damaged, "tiles", victims[1] + ".glb"))
    d, _ = drive(exe, damaged, os.path.join(scratch, "damaged"), route, *part, "--no-frames")
    problems = []
    if d["summary"]["tile_errors"] == 0:
        problems.append("no tile errors reported")
    if d["summary"]["frames_with_missing_tiles"] == 0:
        problems.append("no frame reports missing tiles")
    if d["summary"]["frames"] != a["summary"]["frames"]:
        problems.append("the damaged drive did not complete")
    checks["damaged tiles reported"] = problems

    return report(checks)


if __name__ == "__main__":
    sys.exit(main())
