#!/usr/bin/env python3
"""The panorama's edges on the synthetic region, as scripts/demo makes its panorama of the pass
road (no real data needed): the route runs from the region's near edge over the pass to 15
vertices from its far edge.

Before the border taper, the anchor and the drawn context, this view showed sky below the
region's near edge in both images, the solver sank the region's interior by up to 2.3 km (mean
478 m) against its held border, the band of 4 vertices next to the border moved by 390 m (17 % of
the largest displacement) and the route's end rose 1.3 km into a cone against the sky.

Checks: no sky pixel in the bottom 8 rows of before.png and after.png; the border does not move,
the band of 4 vertices next to it by at most 1 % of the largest displacement; the mean
displacement is at most 100 m; the route's end rises by at most 900 m (it still rises: the
route's far descent hides behind the pass, and lifting it is how the solver shows it).

usage: panorama_edges_test.py SYNTH BAKE PANORAMA SCRATCH"""
import json
import os
import shutil
import subprocess
import sys

import panorama_checks as pc
from checks import report


def run(*args, timeout=900):
    r = subprocess.run(list(args), capture_output=True, text=True, timeout=timeout)
    if r.returncode != 0:
        raise RuntimeError(f"{os.path.basename(args[0])} failed ({r.returncode}): {r.stderr.strip()}")
    return r


def main() -> int:
    synth, bake, panorama, scratch = sys.argv[1:5]
    shutil.rmtree(scratch, ignore_errors=True)
    os.makedirs(scratch)
    region, tiles = os.path.join(scratch, "region"), os.path.join(scratch, "tiles")
    run(synth, "--out", region)
    run(bake, "--dem", os.path.join(region, "dem.tif"), "--roads", os.path.join(region, "roads.osm"), "--out", tiles, "-q")
    route = json.load(open(os.path.join(region, "routes.json")))["routes"][0]
    view = ["--tiles", tiles, "--eye", "42.1571,1.7290,4000", "--look-at", "42.2922,1.7324", "--region", "384",
            "--features", "route,roads", "--route-from-node", str(route["start_node"]), "--route-to-node",
            str(route["end_node"])]
    out, rest_out = os.path.join(scratch, "panorama"), os.path.join(scratch, "rest")
    print(run(panorama, *view, "--out", out).stdout.strip())
    run(panorama, *view, "--out", rest_out, *pc.IDENTITY)
    m = json.load(open(os.path.join(out, "metrics.json")))
    nx, ny = m["region"]["vertices"]
    rest, deformed = pc.glb_terrain(os.path.join(rest_out, "panorama.glb")), pc.glb_terrain(os.path.join(out, "panorama.glb"))
    checks = {}

    problems = []
    for image in ("before.png", "after.png"):
        sky = pc.sky_pixels_in_bottom_rows(os.path.join(out, image), 8)
        if sky:
            problems.append(f"{image}: {sky} sky pixels in the bottom 8 rows: the region's near edge shows")
    checks["terrain down to the images' bottom edge"] = problems

    by_distance = pc.border_displacements(rest, deformed, nx, ny)
    largest, band, mean = max(by_distance), max(by_distance[:5]), pc.mean_displacement(rest, deformed)
    problems = []
    if by_distance[0] != 0:
        problems.append(f"the border moved {by_distance[0]} m")
    if band > 0.01 * largest:
        problems.append(f"the band of 4 vertices next to the border moved {band:.1f} m, more than 1 % of {largest:.0f} m")
    if mean > 100:
        problems.append(f"mean displacement {mean:.0f} m (at most 100 m): the region moved as a whole")
    checks["the deformation fades out at the border and stays local"] = problems

    end_rest, end_after = pc.glb_line_ends(os.path.join(rest_out, "panorama.glb"), "route"), \
        pc.glb_line_ends(os.path.join(out, "panorama.glb"), "route")
    rises = [b[2] - a[2] for a, b in zip(end_rest, end_after)]
    problems = [] if rises and max(rises) <= 900 else [f"the route's ends rise {rises} m (at most 900 m)"]
    checks["the route's end is not raised into a cone"] = problems

    print(f"border band (4 vertices) moved {band:.2f} m of {largest:.0f} m; mean displacement {mean:.1f} m; route ends "
          f"rise {', '.join(f'{r:.0f}' for r in rises)} m; drawn terrain {m['region']['drawn_terrain']['vertices']} around "
          f"{nx} x {ny}; visible {m['visible_fraction']['before']['fraction']:.3f} -> "
          f"{m['visible_fraction']['after']['fraction']:.3f}")
    return report(checks)


if __name__ == "__main__":
    sys.exit(main())
