#!/usr/bin/env python3
"""clearroute-drive --export-web on the Andorra bake: the offline page and its player.

usage: drive_web_test.py DRIVE_EXE TILESET_DIR ROUTES_JSON SCRATCH SHADER_DIR NODE PLAYER_TEST_JS

A short drive (route 1 from 8.0 to 8.3 km, 1 frame a second: 22 frames, 320 x 240 so that software
WebGL in CI takes about a minute), --mode both, the CPU reference frames written beside the page.
Checks:
  1. an --export-web directory that holds something else is refused (one line naming it, a
     non-zero exit, the directory untouched, no DIR.partial left);
  2. the page's files: drive.json's documented fields, drive.bin as long as its frame offsets say,
     one record per frame of metrics.json, every tile it names, three.js and its decoders, the
     shader programs equal to the library's (runtime/shaders/ assembled as deform_shader.cpp
     assembles them), and no http(s) URL in the page's own code;
  3. a second export into the same directory replaces the first;
  4. the player in headless chromium (tests/js/web_player_test.mjs) at frames 0, 10 and 21: no
     console error, the canvas against the CPU frames (mean difference at most 0.25 / 255 away from
     edges, 0.5 / 255 over all pixels, at most 8 % of the pixels differing at all; measured at
     320 x 240: 0.011-0.016, 0.012-0.016 and 2.9-3.9 %, nearly all by one level), its own visible
     fraction within 1 percentage point of metrics.json (measured: equal), and its controls.
"""
import json
import os
import re
import subprocess
import sys

from checks import andorra_route, fresh_directory, report

STRETCH = ("--start-m", "8000", "--end-m", "8300", "--fps", "1", "--width", "320", "--height", "240")
CHECKED_FRAMES = "0,10,21"


def drive(exe, tiles, out, route, *extra):
    args = [exe, "--tiles", tiles, "--from-node", str(route["start"]["node"]), "--to-node", str(route["end"]["node"]),
            "--out", out, "--synchronous", "--no-video", "--mode", "both", *STRETCH, *extra]
    return subprocess.run(args, capture_output=True, text=True, timeout=1800)


def program(shader_dir, stage, main):
    """deform_shader.cpp's assembly of a program from runtime/shaders/."""
    read = lambda name: open(os.path.join(shader_dir, name)).read()
    if stage == "vertex":
        return "#version 300 es\n#line 1 1\n" + read("deform.glsl") + "#line 1 2\n" + read(main)
    return "#version 300 es\n#line 1 2\n" + read(main)


def main() -> int:
    exe, tiles, routes_json, scratch, shader_dir, node, player_test = sys.argv[1:8]
    fresh_directory(scratch)
    route = andorra_route(routes_json, 0)
    checks = {}

    # 1. A directory that is not an export is not overwritten.
    taken = os.path.join(scratch, "taken")
    os.makedirs(taken)
    with open(os.path.join(taken, "notes.txt"), "w") as f:
        f.write("mine\n")
    run = drive(exe, tiles, os.path.join(scratch, "taken_drive"), route, "--export-web", taken, "--max-frames", "2",
                "--no-frames")
    problems = []
    lines = run.stderr.strip().splitlines()
    if run.returncode == 0 or len(lines) != 1 or taken not in lines[0]:
        problems.append(f"exit {run.returncode}, stderr {lines}")
    if os.listdir(taken) != ["notes.txt"] or os.path.exists(taken + ".partial"):
        problems.append(f"{taken} changed: {os.listdir(taken)}, partial left: {os.path.exists(taken + '.partial')}")
    checks["an occupied directory is refused"] = problems

    # 2. The export of a short drive, with the CPU reference frames.
    web, out = os.path.join(scratch, "web"), os.path.join(scratch, "drive")
    run = drive(exe, tiles, out, route, "--export-web", web, "--no-labels")
    problems = []
    if run.returncode != 0:
        checks["the export"] = [f"clearroute-drive failed ({run.returncode}): {run.stderr.strip()}"]
        return report(checks)
    print(run.stdout.strip())
    d = json.load(open(os.path.join(web, "drive.json")))
    m = json.load(open(os.path.join(web, "metrics.json")))
    for key in ("format", "version", "width", "height", "fps", "frames", "views", "tiles", "shaders", "shading", "lines",
                "visibility", "route", "frame_offsets", "binary", "metrics"):
        if key not in d:
            problems.append(f"drive.json has no {key}")
    if d.get("format") != "clearroute-web-drive" or (d.get("width"), d.get("height")) != (320, 240):
        problems.append(f"drive.json: format {d.get('format')}, {d.get('width')} x {d.get('height')}")
    if d.get("frames") != len(m["frames"]) or len(d.get("frame_offsets", [])) != d.get("frames", -1) + 1:
        problems.append(f"{d.get('frames')} frames, {len(d.get('frame_offsets', []))} offsets, metrics.json "
                        f"{len(m['frames'])} frames")
    size = os.path.getsize(os.path.join(web, "drive.bin"))
    if d.get("frame_offsets", [0])[-1] != size:
        problems.append(f"drive.bin is {size} bytes, the offsets end at {d.get('frame_offsets', [0])[-1]}")
    if d.get("views") != ["perspective", "occlusion-free"]:
        problems.append(f"views {d.get('views')}")
    needed = list(d.get("tiles", [])) + ["index.html", "player.js", "lib/three/build/three.module.js",
                                         "lib/three/build/three.core.js", "lib/three/examples/jsm/loaders/GLTFLoader.js",
                                         "lib/three/examples/jsm/loaders/DRACOLoader.js",
                                         "lib/three/examples/jsm/libs/draco/draco_decoder.wasm",
                                         "lib/three/examples/jsm/libs/meshopt_decoder.module.js"]
    problems += [f"{name} missing" for name in needed if not os.path.isfile(os.path.join(web, name))]
    if not d.get("tiles"):
        problems.append("no tiles")
    for name, main_file in (("terrain", ("terrain.vert", "terrain.frag")), ("line", ("line.vert", "line.frag")),
                            ("car", ("car.vert", "solid.frag"))):
        for stage, source in zip(("vertex", "fragment"), main_file):
            path = os.path.join(web, d["shaders"][name][stage])
            if open(path).read() != program(shader_dir, stage, source):
                problems.append(f"{path} is not the library's {name} {stage} program")
    for own in ("index.html", "player.js"):
        text = open(os.path.join(web, own)).read()
        urls = [u for u in re.findall(r"https?://[^\s'\"`)]+", text) if u != "http://www.w3.org/2000/svg"]
        if urls:
            problems.append(f"{own} names {urls}: the page must work offline")
    print(f"export: {d.get('frames')} frames, {len(d.get('tiles', []))} tiles, drive.bin {size / 1e6:.1f} MB "
          f"({size / max(1, d.get('frames', 1)) / 1e3:.0f} kB a frame)")
    checks["the page's files"] = problems

    # 3. A second export into the same directory replaces the first.
    again = drive(exe, tiles, os.path.join(scratch, "again"), route, "--export-web", os.path.join(scratch, "web2"),
                  "--max-frames", "3", "--no-frames")
    problems = []
    if again.returncode != 0:
        problems.append(f"first export into web2 failed: {again.stderr.strip()}")
    again = drive(exe, tiles, os.path.join(scratch, "again"), route, "--export-web", os.path.join(scratch, "web2"),
                  "--max-frames", "2", "--no-frames")
    if again.returncode != 0:
        problems.append(f"second export into web2 failed: {again.stderr.strip()}")
    elif json.load(open(os.path.join(scratch, "web2", "drive.json")))["frames"] != 2:
        problems.append("the second export did not replace the first")
    checks["a previous export is replaced"] = problems

    # 4. The player in headless chromium.
    run = subprocess.run([node, player_test, web, os.path.join(out, "frames"), os.path.join(scratch, "player"),
                          "--frames", CHECKED_FRAMES, "--mean-max", "0.25", "--edge-mean-max", "0.5",
                          "--differing-max", "0.08"], capture_output=True, text=True, timeout=600)
    print(run.stdout.strip())
    checks["the player in headless chromium"] = [] if run.returncode == 0 else [run.stderr.strip()]
    return report(checks)


if __name__ == "__main__":
    sys.exit(main())
