#!/usr/bin/env python3
"""examples/ against an installed package, on the Andorra drive, equal to clearroute-drive.

example_test.py BUILD_DIR SOURCE_DIR SCRATCH CMAKE DRIVE_EXE TILESET ROUTE_GEOJSON [COMPILER_LAUNCHER]

Installs BUILD_DIR (this build, static libraries) into SCRATCH/prefix, configures and builds
examples/ with find_package(clearroute) from there, runs it on TILESET with ROUTE_GEOJSON (Andorra
route 1 as a head unit's GeoJSON polyline) at 1 frame per second, runs clearroute-drive on the
same route file with the same options (occlusion-free view, 1 fps, tiles loaded synchronously)
and checks that the frame count and the mean and worst route-visible fractions are equal."""
import json
import os
import shutil
import subprocess
import sys


def run(args):
    r = subprocess.run(args, capture_output=True, text=True)
    if r.returncode != 0:
        raise RuntimeError(f"{' '.join(args)} failed ({r.returncode}):\n{r.stdout[-3000:]}\n{r.stderr[-3000:]}")
    return r.stdout


def main() -> int:
    if len(sys.argv) not in (8, 9):
        print(__doc__, file=sys.stderr)
        return 2
    build, source, scratch, cmake, drive, tiles, route = sys.argv[1:8]
    launcher = sys.argv[8] if len(sys.argv) == 9 else ""
    prefix, example = os.path.join(scratch, "prefix"), os.path.join(scratch, "example")
    shutil.rmtree(prefix, ignore_errors=True)
    shutil.rmtree(example, ignore_errors=True)
    run([cmake, "--install", build, "--prefix", prefix])
    run([cmake, "-S", os.path.join(source, "examples"), "-B", example, "-G", "Ninja", "-DCMAKE_BUILD_TYPE=Release",
         f"-DCMAKE_PREFIX_PATH={prefix}"] + ([f"-DCMAKE_CXX_COMPILER_LAUNCHER={launcher}"] if launcher else []))
    run([cmake, "--build", example])

    printed = run([os.path.join(example, "occlusion_free_drive"), tiles, route, "1"])
    ours = dict(line.split() for line in printed.strip().splitlines())
    out = os.path.join(scratch, "drive")
    run([drive, "--tiles", tiles, "--route", route, "--mode", "occlusion-free", "--fps", "1", "--synchronous",
         "--no-frames", "--no-video", "--out", out])
    summary = json.load(open(os.path.join(out, "metrics.json")))["summary"]
    theirs = {"frames": summary["frames"],
              "route_visible_fraction_mean": summary["occlusion_free"]["route_visible_fraction_mean"],
              "route_visible_fraction_min": summary["occlusion_free"]["route_visible_fraction_min"]}
    print(f"example: {ours['frames']} frames, route visible mean {float(ours['route_visible_fraction_mean']):.6f}, "
          f"worst {float(ours['route_visible_fraction_min']):.6f}; clearroute-drive: {theirs['frames']} frames, mean "
          f"{theirs['route_visible_fraction_mean']:.6f}, worst {theirs['route_visible_fraction_min']:.6f}")
    problems = []
    if int(ours["frames"]) != theirs["frames"]:
        problems.append(f"frames: example {ours['frames']}, clearroute-drive {theirs['frames']}")
    for key in ("route_visible_fraction_mean", "route_visible_fraction_min"):
        if float(ours[key]) != theirs[key]:
            problems.append(f"{key}: example {float(ours[key])!r}, clearroute-drive {theirs[key]!r}")
    for p in problems:
        print(p, file=sys.stderr)
    return 1 if problems else 0


if __name__ == "__main__":
    try:
        sys.exit(main())
    except RuntimeError as e:
        print(e, file=sys.stderr)
        sys.exit(1)
