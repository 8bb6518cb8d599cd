#!/usr/bin/env python3
"""clearroute-bake's report on Andorra is honest: the DEM statistics (posts, voids, height range)
are those of the baked area, whole file or --bbox, checked against an independent count of the
SRTM .hgt posts (1201 x 1201 big-endian int16, -32768 void; post (c, r) at longitude 1 + c / 1200,
latitude 43 - r / 1200); the bytes written are the tiles', as the files on disk say; tileset.json
records the same statistics.

usage: bake_report_test.py BAKE_EXE N42E001.HGT SCRATCH"""
import array
import json
import math
import os
import re
import shutil
import subprocess
import sys

from checks import report

SIDE, VOID = 1201, -32768
BBOX = (1.45, 42.45, 1.60, 42.60)  # west, south, east, north: the middle of Andorra


def posts(hgt):
    a = array.array("h")
    with open(hgt, "rb") as f:
        a.frombytes(f.read())
    if sys.byteorder == "little":
        a.byteswap()
    assert len(a) == SIDE * SIDE
    return a


def stats_in(a, west, south, east, north):
    n = voids = 0
    lo, hi = math.inf, -math.inf
    c0, c1 = max(0, math.ceil((west - 1) * 1200)), min(SIDE - 1, math.floor((east - 1) * 1200))
    r0, r1 = max(0, math.ceil((43 - north) * 1200)), min(SIDE - 1, math.floor((43 - south) * 1200))
    for r in range(r0, r1 + 1):
        row = a[r * SIDE + c0:r * SIDE + c1 + 1]
        n += len(row)
        valid = [v for v in row if v != VOID]
        voids += len(row) - len(valid)
        if valid:
            lo, hi = min(lo, min(valid)), max(hi, max(valid))
    return n, voids, lo, hi


REPORT = re.compile(r"DEM under the baked area: (\d+) posts \(of (\d+) in the file\), (\d+) voids; \d+ grid vertices "
                    r"filled by interpolation; heights (-?[\d.]+) \.\. (-?[\d.]+) m")
BYTES = re.compile(r"([\d.]+) MB of tiles written")


def tiles_geographic_bbox(out):
    """The WGS84 box around the level-0 tiles of a bake (--bbox selects whole tiles, anchored to the
    CRS origin), from their grid squares clipped to grid.vertex_range, edges densified and
    transformed by GDAL's gdaltransform, grown by the posts the scan reads around the grid (two,
    after rounding outwards: open_dem.cpp's postsUnderGrid) plus one."""
    ts = json.load(open(os.path.join(out, "tileset.json")))
    meta = ts["extras"]["clearroute"]
    grid, crs = meta["grid"], meta["crs"]["name"]
    cells, spacing, vr = grid["tile_cells"], grid["spacing_m"], grid["vertex_range"]
    e0 = n0 = math.inf
    e1 = n1 = -math.inf
    nodes = [ts["root"]]
    while nodes:
        node = nodes.pop()
        nodes += node.get("children", [])
        x = node.get("extras", {}).get("clearroute", {})
        if "content" in node and x.get("level") == 0:
            tx, ty = x["tile"]
            e0, e1 = min(e0, max(tx * cells, vr[0]) * spacing), max(e1, min((tx + 1) * cells, vr[2]) * spacing)
            n0, n1 = min(n0, max(ty * cells, vr[1]) * spacing), max(n1, min((ty + 1) * cells, vr[3]) * spacing)
    points = []
    for k in range(17):
        t = k / 16
        points += [(e0 + t * (e1 - e0), n0), (e0 + t * (e1 - e0), n1), (e0, n0 + t * (n1 - n0)), (e1, n0 + t * (n1 - n0))]
    r = subprocess.run(["gdaltransform", "-s_srs", crs, "-t_srs", "EPSG:4326", "-output_xy"], capture_output=True,
                       text=True, input="".join(f"{e} {n}\n" for e, n in points), timeout=60, check=True)
    lonlat = [tuple(map(float, line.split())) for line in r.stdout.split("\n") if line.strip()]
    post = 4 / 1200
    return (min(p[0] for p in lonlat) - post, min(p[1] for p in lonlat) - post, max(p[0] for p in lonlat) + post,
            max(p[1] for p in lonlat) + post)


def bake(exe, dem, out, *extra):
    r = subprocess.run([exe, "--dem", dem, "--out", out, "--view-directions", "0", "--no-progress", *extra],
                       capture_output=True, text=True, timeout=900)
    if r.returncode != 0:
        raise RuntimeError(f"bake failed ({r.returncode}): {r.stderr.strip()}")
    m, b = REPORT.search(r.stdout), BYTES.search(r.stdout)
    if not m or not b:
        raise RuntimeError(f"report lines not found: {r.stdout}")
    return [int(m[1]), int(m[2]), int(m[3]), float(m[4]), float(m[5])], float(b[1]), r.stdout


def main() -> int:
    exe, hgt, scratch = sys.argv[1:4]
    shutil.rmtree(scratch, ignore_errors=True)
    os.makedirs(scratch)
    a = posts(hgt)
    checks = {}

    def common(out, got, mb, label):
        problems = []
        tiles = sum(os.path.getsize(os.path.join(d, f)) for d, _, files in os.walk(os.path.join(out, "tiles")) for f in files)
        if abs(mb - tiles / 1e6) > 0.051:
            problems.append(f"{label}: report says {mb} MB of tiles, the tiles are {tiles / 1e6:.3f} MB")
        s = json.load(open(os.path.join(out, "tileset.json")))["extras"]["clearroute"]["statistics"]
        if [s["source_posts"], s["source_void_posts"]] != got[:1] + got[2:3] or \
                abs(s["height_min_m"] - got[3]) > 0.05 or abs(s["height_max_m"] - got[4]) > 0.05:
            problems.append(f"{label}: tileset.json statistics {s} differ from the report {got}")
        return problems

    # The whole file: Andorra's grid spans the tile, so the baked area's posts are all of them.
    whole = os.path.join(scratch, "whole")
    got, mb, text = bake(exe, hgt, whole)
    print(text.strip())
    n, voids, lo, hi = stats_in(a, 1, 42, 2, 43)
    problems = common(whole, got, mb, "whole file")
    if got != [n, SIDE * SIDE, voids, float(lo), float(hi)]:
        problems.append(f"report {got}, independent count {[n, SIDE * SIDE, voids, lo, hi]}")
    checks["whole file: posts, voids and heights equal an independent count"] = problems

    # --bbox: the statistics are those of the tiles it selects (whole tiles), not the file's.
    part = os.path.join(scratch, "bbox")
    got, mb, text = bake(exe, hgt, part, "--bbox", ",".join(map(str, BBOX)))
    print(text.strip())
    inner = stats_in(a, *BBOX)
    outer = stats_in(a, *tiles_geographic_bbox(part))
    problems = common(part, got, mb, "--bbox")
    if got[1] != SIDE * SIDE:
        problems.append(f"file posts {got[1]}, expected {SIDE * SIDE}")
    if not inner[0] <= got[0] <= outer[0]:
        problems.append(f"{got[0]} posts: not between the bbox's {inner[0]} and the baked tiles' box's {outer[0]}")
    if not inner[1] <= got[2] <= outer[1]:
        problems.append(f"{got[2]} voids: not between the bbox's {inner[1]} and the baked tiles' box's {outer[1]}")
    if not (outer[2] <= got[3] <= inner[2] and inner[3] <= got[4] <= outer[3]):
        problems.append(f"heights {got[3]} .. {got[4]}: not between the bbox's {inner[2]} .. {inner[3]} and the baked "
                        f"tiles' box's {outer[2]} .. {outer[3]}")
    if not got[0] < n:
        problems.append(f"{got[0]} posts: the whole file's {n}, not the baked tiles'")
    print(f"--bbox {BBOX}: {got[0]} posts, {got[2]} voids, {got[3]} .. {got[4]} m; independent: bbox {inner}, "
          f"baked tiles' box {outer}; whole file {n} posts, {lo} .. {hi} m")
    checks["--bbox: posts, voids and heights are the baked area's"] = problems
    return report(checks)


if __name__ == "__main__":
    sys.exit(main())
