#!/usr/bin/env python3
"""Bad input to clearroute-bake: each failure class exits with its own code, prints one line
naming the file and the problem, and leaves no tileset or tile behind.

usage: bake_bad_input_test.py BAKE_EXE SCRATCH
Fixtures are made with gdal-bin's gdal_create (installed by scripts/setup)."""
import json
import pathlib
import shutil
import subprocess
import sys

# bake/bake_error.h
USAGE, INPUT_MISSING, NOT_A_RASTER, NO_CRS, ALL_NODATA, EMPTY_INTERSECTION, OUTPUT_UNWRITABLE = 2, 3, 4, 5, 6, 7, 8
ROADS_UNREADABLE, ROADS_NO_CRS, ROADS_EMPTY = 10, 11, 12


def gdal_create(path: pathlib.Path, *args: str) -> None:
    subprocess.run(["gdal_create", "-of", "GTiff", "-outsize", "20", "20", "-bands", "1", "-ot", "Float32",
                    *args, str(path)], check=True, capture_output=True)


def main() -> int:
    exe, scratch = sys.argv[1], pathlib.Path(sys.argv[2])
    shutil.rmtree(scratch, ignore_errors=True)
    scratch.mkdir(parents=True)
    good = scratch / "good.tif"
    gdal_create(good, "-burn", "800", "-a_srs", "EPSG:32631", "-a_ullr", "380000", "4701000", "381000", "4700000")
    nocrs = scratch / "nocrs.tif"
    gdal_create(nocrs, "-burn", "800", "-a_ullr", "380000", "4701000", "381000", "4700000")
    nodata = scratch / "nodata.tif"
    gdal_create(nodata, "-burn", "-9999", "-a_nodata", "-9999", "-a_srs", "EPSG:32631",
                "-a_ullr", "380000", "4701000", "381000", "4700000")
    text = scratch / "notes.txt"
    text.write_text("this is not a raster\n")
    blocker = scratch / "a_file"
    blocker.write_text("x")

    # Road inputs. A road problem must not lose the terrain: the tileset is still written.
    def geojson(path: pathlib.Path, coords) -> None:
        feature = {"type": "Feature", "properties": {"highway": "primary"},
                   "geometry": {"type": "LineString", "coordinates": coords}}
        path.write_text(json.dumps({"type": "FeatureCollection", "features": [feature] if coords else []}))
    outside = scratch / "outside.geojson"
    geojson(outside, [[10.0, 10.0], [10.01, 10.01]])
    empty = scratch / "empty.geojson"
    geojson(empty, [])
    corrupt = scratch / "corrupt.osm.pbf"
    corrupt.write_bytes(b"\x00\x00\x00\x0dOSMHeader" + bytes(range(256)) * 4)
    inside = scratch / "inside.geojson"
    geojson(inside, [[1.5375, 42.4365], [1.5390, 42.4370]])
    subprocess.run(["ogr2ogr", "-f", "ESRI Shapefile", str(scratch / "noprj.shp"), str(inside)], check=True,
                   capture_output=True)
    (scratch / "noprj.prj").unlink()
    road_cases = [
        ("roads wholly outside the DEM", outside, 0, "outside.geojson"),
        ("empty road file", empty, ROADS_EMPTY, "empty.geojson"),
        ("corrupt PBF", corrupt, ROADS_UNREADABLE, "corrupt.osm.pbf"),
        ("roads without CRS", scratch / "noprj.shp", ROADS_NO_CRS, "noprj.shp"),
    ]

    cases = [
        ("missing file", ["--dem", str(scratch / "nope.hgt")], INPUT_MISSING, "nope.hgt"),
        ("not a raster", ["--dem", str(text)], NOT_A_RASTER, "notes.txt"),
        ("no CRS", ["--dem", str(nocrs)], NO_CRS, "nocrs.tif"),
        ("all nodata", ["--dem", str(nodata)], ALL_NODATA, "nodata.tif"),
        ("empty intersection", ["--dem", str(good), "--bbox", "10,10,11,11"], EMPTY_INTERSECTION, "good.tif"),
        ("unwritable output", ["--dem", str(good)], OUTPUT_UNWRITABLE, "a_file"),
        ("bad option", ["--dem", str(good), "--grid", "-5"], USAGE, "--grid"),
        ("unknown codec", ["--dem", str(good), "--codec", "zstd"], USAGE, "--codec"),
        ("meshopt tiles too large", ["--dem", str(good), "--codec", "meshopt", "--tile-cells", "2000"], USAGE,
         "--codec meshopt"),
        ("missing argument", ["--dem"], USAGE, ""),
    ]
    passed = failed = 0
    codes = {}
    for name, args, code, mention in cases:
        out = scratch / ("out_" + name.replace(" ", "_"))
        if name == "unwritable output":
            out = blocker / "sub"  # a directory under a regular file cannot exist, even for root
        run = subprocess.run([exe, *args, "--out", str(out), "--no-progress"] if name != "missing argument"
                             else [exe, *args], capture_output=True, text=True)
        lines = [l for l in run.stderr.splitlines() if l.strip()]
        problems = []
        if run.returncode != code:
            problems.append(f"exit {run.returncode}, expected {code}")
        if code != USAGE or name in ("bad option", "meshopt tiles too large"):
            if len(lines) != 1:
                problems.append(f"expected one line on stderr, got {len(lines)}: {lines}")
            elif mention not in lines[0]:
                problems.append(f"message does not name {mention!r}: {lines[0]}")
        if out.exists() and any(out.rglob("*")):
            problems.append(f"output written: {sorted(str(p) for p in out.rglob('*'))[:3]}")
        codes.setdefault(code, name)
        print(f"{'ok  ' if not problems else 'FAIL'} {name}: exit {run.returncode}: {lines[0] if lines else ''}")
        for p in problems:
            print("     ", p)
        passed += not problems
        failed += bool(problems)
    for name, roads, code, mention in road_cases:
        out = scratch / ("out_" + name.replace(" ", "_"))
        run = subprocess.run([exe, "--dem", str(good), "--roads", str(roads), "--out", str(out), "--no-progress"],
                             capture_output=True, text=True)
        lines = [l for l in run.stderr.splitlines() if l.strip()]
        problems = []
        if run.returncode != code:
            problems.append(f"exit {run.returncode}, expected {code}")
        if not any(mention in l for l in lines):
            problems.append(f"no message names {mention!r}: {lines}")
        if not (out / "tileset.json").exists():
            problems.append("the terrain bake was lost (no tileset.json)")
        if (out / "routing_graph.bin").exists():
            problems.append("a routing graph was written without roads")
        print(f"{'ok  ' if not problems else 'FAIL'} {name}: exit {run.returncode}: {lines[-1] if lines else ''}")
        for p in problems:
            print("     ", p)
        passed += not problems
        failed += bool(problems)
    print(f"{passed} passed, {failed} failed")
    return 0 if failed == 0 else 1


if __name__ == "__main__":
    sys.exit(main())
