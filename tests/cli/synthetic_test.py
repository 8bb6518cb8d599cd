"""The occlusion-free view on the synthetic demo region (issue 5: "the same holds on the synthetic
demo region"): generate it, bake it, drive its pass road as scripts/demo does (100 km/h, 2 fps,
--mode both, here with synchronous loading so the run is deterministic), and check the acceptance:
the perspective hides part of the route; the deformed view shows >= 99 % on average and >= 95 % in
every frame, with no side violations or fold-overs and at most 1.5 times the perspective jitter.

    synthetic_test.py SYNTH_EXE BAKE_EXE DRIVE_EXE SCRATCH_DIR
"""
import json
import os
import shutil
import subprocess
import sys

from checks import occlusion_free_problems, report


def run(args):
    done = subprocess.run(args, capture_output=True, text=True)
    if done.returncode != 0:
        raise SystemExit(f"{os.path.basename(args[0])} exited {done.returncode}: {done.stderr.strip()[-2000:]}")
    return done.stdout


def main():
    synth, bake, drive, scratch = sys.argv[1:5]
    shutil.rmtree(scratch, ignore_errors=True)
    os.makedirs(scratch)
    region, tiles, out = (os.path.join(scratch, d) for d in ("region", "tiles", "drive"))
    run([synth, "--out", region])
    run([bake, "--dem", os.path.join(region, "dem.tif"), "--roads", os.path.join(region, "roads.osm"), "--out", tiles])
    route = json.load(open(os.path.join(region, "routes.json")))["routes"][0]
    line = run([drive, "--tiles", tiles, "--from-node", str(route["start_node"]), "--to-node", str(route["end_node"]),
                "--speed", "100", "--fps", "2", "--mode", "both", "--synchronous", "--no-video", "--no-frames",
                "--out", out])
    print(line.strip())
    metrics = json.load(open(os.path.join(out, "metrics.json")))
    summary = metrics["summary"]
    p = summary["perspective"]

    checks = {}
    checks["the perspective view hides part of the pass road"] = (
        [] if p["route_visible_fraction_min"] < 0.9 else [f"worst perspective frame {p['route_visible_fraction_min']:.4f}"])
    checks["occlusion-free acceptance on the synthetic pass road"] = occlusion_free_problems(metrics, "pass road")
    return report(checks)


if __name__ == "__main__":
    sys.exit(main())
