#!/usr/bin/env python3
"""clearroute-panorama on the Andorra data, and on bad input.

usage: panorama_test.py PANORAMA_EXE TILESET_DIR OSM_PBF DEM NODE VALIDATE_GLTF_MJS SCRATCH

Checks:
  1. The Grandvalira viewpoint (eye over the Valira d'Orient south-west of the ski area, looking
     north-east at Soldeu / El Tarter and Grau Roig / Pas de la Casa): the ordinary view hides at
     least 20 % of the pistes and lifts, the panorama shows at least 95 % of them; before.png,
     after.png, panorama.glb (0 errors in the Khronos validator) and metrics.json with every energy
     term before and after, the iterations, the time and the visible fractions.
  1b. A region 4 x 4 times larger (--region 1024) from the tiles: taken from level 2 of the
     pyramid (256 x 256 vertices at 200 m), so it costs about the same; the solver runs on it and
     lowers its energy.
  2. The panorama's edges (panorama_checks.py): the region's border does not move and the band
     next to it barely does (before the border taper: 116 m); the lifts' ends are not raised into
     cones (the steepest terrain within 300 m of them steepens by at most 12 degrees on average, no
     end rises by more than 1 km; 9.3 degrees and 754 m now, 16.4 degrees and 1249 m before the
     taper and the anchor); both images show terrain down to their bottom edge.
  3. The same view from the DEM and the OSM file directly (the bake's stages): it runs and improves.
  4. Bad input: a camera looking away from the region, an empty feature set, features outside the
     DEM, a missing tileset and malformed arguments each fail with the exit code of their class
     (cli/exit_codes.h), one line naming the input, and nothing written.
"""
import json
import os
import shutil
import subprocess
import sys

import panorama_checks as pc

EYE, LOOK_AT = "42.49,1.63,4200", "42.55,1.70"
TERMS = ("curvature", "tangential", "screen", "back_face", "occlusion", "total")


def run(exe, *args):
    return subprocess.run([exe, *args], capture_output=True, text=True, timeout=900)


def check_outputs(out, problems, label):
    for name in ("before.png", "after.png", "panorama.glb", "metrics.json"):
        if not os.path.isfile(os.path.join(out, name)):
            problems.append(f"{label}: {name} missing")
    if os.path.exists(out + ".partial"):
        problems.append(f"{label}: the staging directory was left behind")


def main() -> int:
    exe, tiles, osm, dem, node, validator, scratch = sys.argv[1:8]
    shutil.rmtree(scratch, ignore_errors=True)
    os.makedirs(scratch)
    problems = []

    # 1. The acceptance viewpoint, from the baked tiles.
    out = os.path.join(scratch, "grandvalira")
    r = run(exe, "--tiles", tiles, "--osm", osm, "--eye", EYE, "--look-at", LOOK_AT, "--features", "pistes,lifts",
            "--out", out)
    if r.returncode != 0:
        print(f"FAIL: the Grandvalira panorama failed ({r.returncode}): {r.stderr.strip()}")
        return 1
    print(r.stdout.strip())
    check_outputs(out, problems, "tiles")
    m = json.load(open(os.path.join(out, "metrics.json")))
    before = m["visible_fraction"]["before"]["fraction"]
    after = m["visible_fraction"]["after"]["fraction"]
    if before > 0.80:
        problems.append(f"the ordinary view shows {before:.3f} of the pistes and lifts: it must hide at least 20 %")
    if after < 0.95:
        problems.append(f"the panorama shows only {after:.3f} of the pistes and lifts (needs >= 0.95)")
    for kind in ("piste", "lift"):
        if kind not in m["visible_fraction"]["after"]["by_kind"]:
            problems.append(f"no {kind} samples counted")
    for when in ("before", "after"):
        for term in TERMS:
            if term not in m["energies"][when]:
                problems.append(f"energies.{when}.{term} missing")
    # Zero at the identity up to rounding (the rest shape and the current one are the same
    # positions through different expressions).
    if abs(m["energies"]["before"]["tangential"]) > 1e-12 or abs(m["energies"]["before"]["curvature"]) > 1e-12:
        problems.append("the shape energies are not zero for the undeformed terrain")
    if m["solver"]["iterations"] <= 0 or m["time_s"] <= 0:
        problems.append("iterations or time not reported")
    v = subprocess.run([node, validator, os.path.join(out, "panorama.glb")], capture_output=True, text=True)
    if v.returncode != 0:
        problems.append(f"Khronos validator: {v.stdout.strip()} {v.stderr.strip()}")
    print(f"tiles: visible {before:.3f} -> {after:.3f}; E_curv {m['energies']['after']['curvature']:.4g}, "
          f"E_tang {m['energies']['after']['tangential']:.4g}; solver {m['solver']['seconds']:.2f} s")

    # 1b. A region 4 x 4 times larger, from the tiles: taken from level 2 of the pyramid, so the
    #     solver gets the same 256 x 256 vertices (at 200 m) and costs about the same.
    out_big = os.path.join(scratch, "grandvalira_1024")
    r = run(exe, "--tiles", tiles, "--osm", osm, "--eye", EYE, "--look-at", LOOK_AT, "--features", "pistes,lifts",
            "--region", "1024", "--out", out_big)
    if r.returncode != 0:
        problems.append(f"the 1024-vertex region failed ({r.returncode}): {r.stderr.strip()}")
    else:
        mb = json.load(open(os.path.join(out_big, "metrics.json")))
        if mb["region"]["vertices"] != [256, 256] or abs(mb["region"]["spacing_m"] - 200) > 1e-9:
            problems.append(f"the 1024-vertex region is not level 2's 256 x 256 at 200 m: {mb['region']}")
        if not any("level 2" in w for w in mb["warnings"]):
            problems.append(f"the 1024-vertex region does not say it used level 2: {mb['warnings']}")
        # The solver runs on it and lowers its energy; how well its weights suit 200 m cells with
        # the eye inside the region is the solver's matter, so visibility is printed, not checked.
        if not mb["energies"]["after"]["total"] < mb["energies"]["before"]["total"]:
            problems.append(f"the 1024-vertex region: the energy did not fall: {mb['energies']}")
        b, a = mb["visible_fraction"]["before"]["fraction"], mb["visible_fraction"]["after"]["fraction"]
        print(f"tiles, region 1024 from level 2: visible {b:.3f} -> {a:.3f}; solver {mb['solver']['seconds']:.2f} s "
              f"(256 x 256 at level 0: {m['solver']['seconds']:.2f} s)")

    # 2. The edges, against the rest surface of the same region.
    rest_out = os.path.join(scratch, "grandvalira_rest")
    r = run(exe, "--tiles", tiles, "--osm", osm, "--eye", EYE, "--look-at", LOOK_AT, "--features", "pistes,lifts",
            "--out", rest_out, *pc.IDENTITY)
    if r.returncode != 0:
        problems.append(f"the rest-surface run failed ({r.returncode}): {r.stderr.strip()}")
    else:
        nx, ny = m["region"]["vertices"]
        spacing = m["region"]["spacing_m"]
        rest, deformed = pc.glb_terrain(os.path.join(rest_out, "panorama.glb")), pc.glb_terrain(os.path.join(out, "panorama.glb"))
        by_distance = pc.border_displacements(rest, deformed, nx, ny)
        if by_distance[0] != 0 or m["displacement_m"]["border_max"] != 0:
            problems.append(f"the border moved: {by_distance[0]} m (metrics: {m['displacement_m']['border_max']})")
        if max(by_distance[:3]) > 0.01 * max(by_distance):
            problems.append(f"the band of 2 vertices next to the border moved {max(by_distance[:3]):.1f} m, more than 1 % of "
                            f"the largest displacement {max(by_distance):.1f} m")
        ends = pc.feature_end_changes(os.path.join(rest_out, "panorama.glb"), os.path.join(out, "panorama.glb"), "lift",
                                      nx, ny, spacing)
        steepening = sum(e[0] for e in ends) / max(1, len(ends))
        rise = max(e[1] for e in ends) if ends else 0
        if not ends or steepening > 12 or rise > 1000:
            problems.append(f"lift ends raised into cones: {len(ends)} ends steepen by {steepening:.1f} degrees on average "
                            f"(at most 12), the highest rises {rise:.0f} m (at most 1000)")
        for image in ("before.png", "after.png"):
            sky = pc.sky_pixels_in_bottom_rows(os.path.join(out, image), 8)
            if sky:
                problems.append(f"{image}: {sky} sky pixels in the bottom 8 rows: the region's near edge shows")
        drawn = m["region"]["drawn_terrain"]["vertices"]
        print(f"edges: border band (2 vertices) moved {max(by_distance[:3]):.2f} m of {max(by_distance):.0f} m; lift ends "
              f"steepen {steepening:.1f} deg on average, rise at most {rise:.0f} m; drawn terrain {drawn[0]} x {drawn[1]} "
              f"vertices around the {nx} x {ny} region")

    # 3. The same view straight from the DEM and the OSM file.
    out_dem = os.path.join(scratch, "from_dem")
    r = run(exe, "--dem", dem, "--roads", osm, "--eye", EYE, "--look-at", LOOK_AT, "--features", "pistes,lifts",
            "--out", out_dem)
    if r.returncode != 0:
        problems.append(f"--dem run failed ({r.returncode}): {r.stderr.strip()}")
    else:
        check_outputs(out_dem, problems, "dem")
        md = json.load(open(os.path.join(out_dem, "metrics.json")))
        b, a = md["visible_fraction"]["before"]["fraction"], md["visible_fraction"]["after"]["fraction"]
        print(f"dem: visible {b:.3f} -> {a:.3f}")
        if a <= b:
            problems.append(f"--dem: the panorama did not improve visibility ({b:.3f} -> {a:.3f})")

    # 4. Bad input.
    far = os.path.join(scratch, "far.geojson")
    with open(far, "w") as f:
        json.dump({"type": "FeatureCollection", "features": [{"type": "Feature", "properties": {}, "geometry": {
            "type": "LineString", "coordinates": [[5.0, 45.0], [5.1, 45.1]]}}]}, f)
    base = ["--tiles", tiles, "--osm", osm]
    cases = [
        ("camera looking away", 7, "looks away",
         base + ["--eye", EYE, "--look-at", LOOK_AT, "--region-centre", "42.45,1.45", "--region", "64",
                 "--features", "pistes"]),
        ("empty feature set", 7, "empty feature set",
         base + ["--eye", "42.27,1.20,3000", "--look-at", "42.30,1.20", "--features", "pistes,lifts"]),
        ("features outside the DEM", 7, far,
         base + ["--eye", EYE, "--look-at", LOOK_AT, "--features", far]),
        ("unknown feature kind", 2, "slopes",
         base + ["--eye", EYE, "--look-at", LOOK_AT, "--features", "slopes"]),
        ("missing tileset", 3, "no_such_tileset",
         ["--tiles", os.path.join(scratch, "no_such_tileset"), "--eye", EYE, "--look-at", LOOK_AT,
          "--features", "roads"]),
        ("eye without a height", 2, "--eye", base + ["--eye", "42.49,1.63", "--look-at", LOOK_AT,
                                                   "--features", "pistes"]),
        ("both --tiles and --dem", 2, "--tiles or --dem",
         base + ["--dem", dem, "--eye", EYE, "--look-at", LOOK_AT, "--features", "pistes"]),
    ]
    for label, code, needle, args in cases:
        bad_out = os.path.join(scratch, "bad_" + label.replace(" ", "_"))
        r = run(exe, *args, "--out", bad_out)
        first = r.stderr.strip().splitlines()[0] if r.stderr.strip() else ""
        if r.returncode != code:
            problems.append(f"{label}: exit {r.returncode}, expected {code} ({r.stderr.strip()})")
        if needle not in first:
            problems.append(f"{label}: the first error line does not name '{needle}': {first!r}")
        if len(r.stderr.strip().splitlines()) != 1:
            problems.append(f"{label}: expected one error line, got: {r.stderr.strip()!r}")
        if os.path.exists(bad_out) or os.path.exists(bad_out + ".partial"):
            problems.append(f"{label}: output was written")
        print(f"{label}: exit {r.returncode}: {first}")

    for p in problems:
        print("FAIL:", p)
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())
