#!/usr/bin/env python3
"""Bad input to clearroute-bake: each failure class exits with its own code (cli/exit_codes.h),
prints one line naming the file or option and the problem, and leaves no tileset or tile behind.
Road problems cost the roads, not the terrain. Also the inputs that must work: GDAL /vsi paths
(the same tiles as the plain file), --config passed to GDAL, --quiet, implausible heights and
OSM oddities as warnings.

usage: bake_bad_input_test.py BAKE_EXE SCRATCH
Fixtures are made with gdal-bin's gdal_create and ogr2ogr (installed by scripts/setup) and in
plain Python (raw rasters behind VRTs, OSM XML, gzip and zip archives)."""
import gzip
import json
import os
import pathlib
import random
import shutil
import struct
import subprocess
import sys
import zipfile

# cli/exit_codes.h, the one table of every tool.
OK, USAGE, INPUT_MISSING, NOT_A_RASTER, NO_CRS, ALL_NODATA, EMPTY_INTERSECTION, OUTPUT_UNWRITABLE, BAD_DATA = \
    0, 2, 3, 4, 5, 6, 7, 8, 9
ROADS_UNREADABLE, ROADS_NO_CRS, ROADS_EMPTY = 10, 11, 12
TIMEOUT_S = 60  # a FIFO or an uncapped grid would hang: a run that takes longer fails


def gdal_create(path: pathlib.Path, *args: str) -> None:
    subprocess.run(["gdal_create", "-of", "GTiff", "-outsize", "20", "20", "-bands", "1", "-ot", "Float32",
                    *args, str(path)], check=True, capture_output=True)


def raw_raster(path: pathlib.Path, values, width: int, height: int) -> None:
    """A Float32 raster of `values` (row-major) in EPSG:32631 with 50 m cells: a VRT over raw bytes."""
    raw = path.with_suffix(".raw")
    raw.write_bytes(struct.pack(f"<{width * height}f", *values))
    path.write_text(f"""<VRTDataset rasterXSize="{width}" rasterYSize="{height}">
  <SRS>EPSG:32631</SRS>
  <GeoTransform>380000, 50, 0, 4701000, 0, -50</GeoTransform>
  <VRTRasterBand dataType="Float32" band="1" subClass="VRTRawRasterBand">
    <SourceFilename relativeToVRT="1">{raw.name}</SourceFilename>
    <ImageOffset>0</ImageOffset><PixelOffset>4</PixelOffset><LineOffset>{4 * width}</LineOffset>
    <ByteOrder>LSB</ByteOrder>
  </VRTRasterBand>
</VRTDataset>
""")


def osm_xml(path: pathlib.Path, nodes, ways) -> None:
    """nodes: (id, lat, lon) with lat/lon as the text to write; ways: (id, [node ids], highway)."""
    lines = ['<?xml version="1.0" encoding="UTF-8"?>', '<osm version="0.6" generator="test">']
    lines += [f'  <node id="{i}" lat="{lat}" lon="{lon}"/>' for i, lat, lon in nodes]
    for wid, refs, highway in ways:
        lines.append(f'  <way id="{wid}">' + "".join(f'<nd ref="{r}"/>' for r in refs) +
                     f'<tag k="highway" v="{highway}"/></way>')
    lines.append("</osm>")
    path.write_text("\n".join(lines) + "\n")


def run(exe, args):
    try:
        return subprocess.run([exe, *args], capture_output=True, text=True, timeout=TIMEOUT_S)
    except subprocess.TimeoutExpired:
        return None


def exit_problems(r, code, mention, one_line):
    """The run finished with `code`, and its stderr (one line when `one_line`) names `mention`."""
    if r is None:
        return [f"did not finish within {TIMEOUT_S} s"]
    problems = []
    lines = [l for l in r.stderr.splitlines() if l.strip()]
    if r.returncode != code:
        problems.append(f"exit {r.returncode}, expected {code}")
    if one_line and len(lines) != 1:
        problems.append(f"expected one line on stderr, got {len(lines)}: {lines}")
    elif not any(mention in l for l in lines):
        problems.append(f"no message names {mention!r}: {lines}")
    return problems


def main() -> int:
    exe, scratch = sys.argv[1], pathlib.Path(sys.argv[2])
    shutil.rmtree(scratch, ignore_errors=True)
    scratch.mkdir(parents=True)
    # A 1 km square at 50 m in UTM 31N (Andorra's zone), so the roads below can lie inside it.
    ullr = ["-a_ullr", "380000", "4701000", "381000", "4700000"]
    good = scratch / "good.tif"
    gdal_create(good, "-burn", "800", "-a_srs", "EPSG:32631", *ullr)
    nocrs = scratch / "nocrs.tif"
    gdal_create(nocrs, "-burn", "800", *ullr)
    nodata = scratch / "nodata.tif"
    gdal_create(nodata, "-burn", "-9999", "-a_nodata", "-9999", "-a_srs", "EPSG:32631", *ullr)
    text = scratch / "notes.txt"
    text.write_text("this is not a raster\n")
    blocker = scratch / "a_file"
    blocker.write_text("x")
    fifo = scratch / "dem.fifo"
    os.mkfifo(fifo)
    road_fifo = scratch / "roads.osm"
    os.mkfifo(road_fifo)

    # One +inf post in an otherwise plausible DEM; mostly implausible heights (random bytes as a
    # DEM); a few implausible posts (a warning); a void wider than --void-search.
    heights = [800.0 + 3 * (k % 20) + 2 * (k // 20) for k in range(400)]
    with_inf = scratch / "inf.vrt"
    raw_raster(with_inf, heights[:7 * 20 + 12] + [float("inf")] + heights[7 * 20 + 13:], 20, 20)
    rng = random.Random(7)
    noise = scratch / "noise.vrt"
    raw_raster(noise, [float(rng.randint(-32767, 32767)) for _ in range(400)], 20, 20)
    spikes = scratch / "spikes.vrt"
    raw_raster(spikes, heights[:50] + [12000.0] + heights[51:], 20, 20)
    holed = scratch / "holed.vrt"  # a 10 x 10 block of NaN (void) posts
    raw_raster(holed, [float("nan") if 5 <= k % 20 < 15 and 5 <= k // 20 < 15 else h for k, h in enumerate(heights)],
               20, 20)

    # GDAL virtual file systems: the same DEM gzipped and zipped.
    gz = scratch / "good.tif.gz"
    gz.write_bytes(gzip.compress(good.read_bytes(), mtime=0))
    zipped = scratch / "dem.zip"
    with zipfile.ZipFile(zipped, "w", zipfile.ZIP_DEFLATED) as z:
        z.write(good, "inner/good.tif")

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
    inside = scratch / "inside.geojson"  # (1.5445, 42.4458) .. (1.5492, 42.4495) lie inside good.tif
    geojson(inside, [[1.5450, 42.4460], [1.5480, 42.4480]])
    subprocess.run(["ogr2ogr", "-f", "ESRI Shapefile", str(scratch / "noprj.shp"), str(inside)], check=True,
                   capture_output=True)
    (scratch / "noprj.prj").unlink()
    # One way running back and forth between two nodes 20,000 times (inside the DEM).
    a, b = ("42.4466", "1.5460"), ("42.4470", "1.5470")
    back_and_forth = scratch / "back_and_forth.osm"
    osm_xml(back_and_forth, [(1, *a), (2, *b)], [(10, [1, 2] * 20000, "primary")])
    # OSM oddities, all inside the DEM: node 2 twice with other coordinates, way 10 twice, node 5
    # at lat 1000 and node 6 at lat nan (their ways 12 and 13 are dropped, the file is not).
    odd = scratch / "oddities.osm"
    osm_xml(odd, [(1, "42.4466", "1.5460"), (2, "42.4470", "1.5470"), (2, "42.4471", "1.5471"),
                  (3, "42.4475", "1.5480"), (4, "42.4480", "1.5465"), (5, "1000", "1.5466"), (6, "nan", "1.5467")],
            [(10, [1, 2], "primary"), (11, [2, 3], "primary"), (10, [3, 4], "primary"), (12, [4, 5], "primary"),
             (13, [3, 6], "primary")])

    def out_dir(name):
        return scratch / ("out_" + name.replace(" ", "_").replace("/", "_"))

    passed = failed = 0

    def verdict(name, run_, problems):
        nonlocal passed, failed
        lines = [] if run_ is None else [l for l in run_.stderr.splitlines() if l.strip()]
        code = "timeout" if run_ is None else run_.returncode
        print(f"{'ok  ' if not problems else 'FAIL'} {name}: exit {code}: {lines[-1] if lines else ''}")
        for p in problems:
            print("     ", p)
        passed += not problems
        failed += bool(problems)

    # 1. Failures: (name, arguments without --out, exit code, text the one line must contain).
    cases = [
        ("missing file", ["--dem", str(scratch / "nope.hgt")], INPUT_MISSING, "nope.hgt"),
        ("not a raster", ["--dem", str(text)], NOT_A_RASTER, "notes.txt"),
        ("a FIFO as the DEM", ["--dem", str(fifo)], NOT_A_RASTER, "not a regular file"),
        ("no CRS", ["--dem", str(nocrs)], NO_CRS, "nocrs.tif"),
        ("all nodata", ["--dem", str(nodata)], ALL_NODATA, "nodata.tif"),
        ("empty intersection", ["--dem", str(good), "--bbox", "10,10,11,11"], EMPTY_INTERSECTION, "good.tif"),
        ("unwritable output", ["--dem", str(good)], OUTPUT_UNWRITABLE, "a_file"),
        ("one +inf post", ["--dem", str(with_inf)], BAD_DATA, "non-finite height at (12, 7)"),
        ("random bytes as heights", ["--dem", str(noise)], BAD_DATA, "plausible"),
        ("a void wider than --void-search", ["--dem", str(holed), "--void-search", "2"], BAD_DATA,
         "holed.vrt: a DEM void near grid vertex"),
        ("a GDAL option it passes on", ["--dem", str(good), "--config", "GDAL_SKIP", "GTiff"], NOT_A_RASTER, "good.tif"),
        ("negative grid", ["--dem", str(good), "--grid", "-5"], USAGE, "--grid"),
        ("unknown codec", ["--dem", str(good), "--codec", "zstd"], USAGE, "--codec"),
        ("meshopt tiles too large", ["--dem", str(good), "--codec", "meshopt", "--tile-cells", "1024", "--grid", "100"],
         USAGE, "--codec meshopt"),
        ("grid of a millimetre", ["--dem", str(good), "--grid", "0.001"], USAGE, "--max-cells"),
        ("huge tiles", ["--dem", str(good), "--tile-cells", "100000"], USAGE, "--tile-cells"),
        ("negative silhouette sigma", ["--dem", str(good), "--silhouette-sigma", "-1"], USAGE, "--silhouette-sigma"),
        ("zero landmark spacing", ["--dem", str(good), "--landmark-spacing", "0"], USAGE, "--landmark-spacing"),
        ("negative void search", ["--dem", str(good), "--void-search", "-1"], USAGE, "--void-search"),
        ("zero threads", ["--dem", str(good), "--threads", "0"], USAGE, "--threads"),
        ("negative threads", ["--dem", str(good), "--threads", "-1"], USAGE, "--threads"),
        ("bad plausible heights", ["--dem", str(good), "--plausible-heights", "9000,-500"], USAGE, "--plausible-heights"),
        ("unknown road class", ["--dem", str(good), "--road-classes", "primary,secondry"], USAGE,
         "unknown value 'secondry' (did you mean 'secondary'?); valid values: motorway"),
        ("misspelt option", ["--dme", str(good)], USAGE, "unknown option --dme; did you mean --dem?"),
        ("missing --dem", [], USAGE, "missing required option --dem"),
    ]
    for name, args, code, mention in cases:
        out = blocker / "sub" if name == "unwritable output" else out_dir(name)
        r = run(exe, [*args, "--out", str(out), "--no-progress"])
        problems = exit_problems(r, code, mention, one_line=True)
        written = sorted(str(p) for p in out.rglob("*") if p.is_file()) if out.exists() else []
        if written:
            problems.append(f"output written: {written[:3]}")
        verdict(name, r, problems)

    # Both required options missing: every one named; a missing value.
    for name, args, mention in [("nothing given", [], "missing required options --dem and --out"),
                                ("an option without its value", ["--dem"], "--dem")]:
        r = run(exe, args)
        verdict(name, r, exit_problems(r, USAGE, mention, one_line=True))

    # 2. Road problems: the terrain is baked, the roads are not, the line names the file.
    road_cases = [
        ("roads wholly outside the DEM", outside, OK, "outside.geojson"),
        ("empty road file", empty, ROADS_EMPTY, "empty.geojson"),
        ("corrupt PBF", corrupt, ROADS_UNREADABLE, "corrupt.osm.pbf"),
        ("roads without CRS", scratch / "noprj.shp", ROADS_NO_CRS, "noprj.shp"),
        ("a FIFO as the road file", road_fifo, ROADS_UNREADABLE, "not a regular file"),
        ("one way back and forth 20,000 times", back_and_forth, ROADS_UNREADABLE, "more than 16 edges join nodes 1 and 2"),
    ]
    for name, roads, code, mention in road_cases:
        out = out_dir(name)
        r = run(exe, ["--dem", str(good), "--roads", str(roads), "--out", str(out), "--no-progress"])
        problems = exit_problems(r, code, mention, one_line=False)
        if not (out / "tileset.json").exists():
            problems.append("the terrain bake was lost (no tileset.json)")
        if (out / "routing_graph.bin").exists():
            problems.append("a routing graph was written without roads")
        verdict(name, r, problems)

    # 3. What must work.
    # OSM oddities: warned about and counted in the report; the good ways are baked.
    out = out_dir("oddities")
    r = run(exe, ["--dem", str(good), "--roads", str(odd), "--out", str(out), "--no-progress"])
    problems = []
    if r is None or r.returncode != OK:
        problems.append(f"exit {None if r is None else r.returncode}: {'' if r is None else r.stderr.strip()}")
    else:
        for needle in ("1 node ids appear again with other coordinates", "1 way ids appear again",
                       "2 nodes have an invalid location", "the 2 ways using them were dropped"):
            if needle not in r.stderr:
                problems.append(f"no warning {needle!r}: {r.stderr.strip()}")
        if "OSM oddities: 1 node ids repeated with other coordinates, 1 way ids repeated (dropped), 2 nodes with an " \
           "invalid location (2 ways dropped)" not in r.stdout:
            problems.append(f"the report does not count them: {r.stdout.strip()}")
        if "roads: 2 ways" not in r.stdout:
            problems.append(f"expected the 2 good ways (10 and 11) baked: {r.stdout.strip()}")
        if not (out / "routing_graph.bin").exists():
            problems.append("no routing graph")
    verdict("OSM oddities are warnings", r, problems)

    # A few implausible heights: a warning, the bake goes on.
    r = run(exe, ["--dem", str(spikes), "--out", str(out_dir("spikes")), "--no-progress"])
    problems = [] if r and r.returncode == OK and "1 heights are outside the plausible -500 .. 9000 m" in r.stderr \
        else [f"expected exit 0 and a warning: {r.stderr.strip() if r else 'timeout'}"]
    verdict("a few implausible heights warn", r, problems)

    # --quiet: nothing but errors.
    r = run(exe, ["--dem", str(spikes), "--out", str(out_dir("quiet")), "-q"])
    problems = [] if r and r.returncode == OK and r.stdout == "" and r.stderr == "" \
        else [f"expected no output: stdout {r.stdout!r} stderr {r.stderr!r}" if r else "timeout"]
    verdict("--quiet prints nothing", r, problems)

    # GDAL /vsi paths give the same tiles as the plain file.
    def tiles_of(out):
        return {str(p.relative_to(out)): p.read_bytes() for p in sorted((out / "tiles").rglob("*.glb"))}
    plain = out_dir("plain")
    baseline = run(exe, ["--dem", str(good), "--out", str(plain), "-q"])
    for name, path in [("/vsigzip/", f"/vsigzip/{gz}"), ("/vsizip/", f"/vsizip/{zipped}/inner/good.tif")]:
        out = out_dir(name)
        r = run(exe, ["--dem", path, "--out", str(out), "-q"])
        problems = []
        if baseline is None or baseline.returncode != OK:
            problems.append("the plain bake failed")
        elif r is None or r.returncode != OK:
            problems.append(f"exit {None if r is None else r.returncode}: {'' if r is None else r.stderr.strip()}")
        elif not tiles_of(plain) or tiles_of(out) != tiles_of(plain):
            problems.append("the tiles differ from the plain file's")
        verdict(f"a DEM through {name}", r, problems)

    print(f"{passed} passed, {failed} failed")
    return 0 if failed == 0 else 1


if __name__ == "__main__":
    sys.exit(main())
