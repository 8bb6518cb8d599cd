"""The occlusion-free view on the synthetic demo region (issue 5: "the same holds on the synthetic
demo region"): generate it, bake it, drive its pass road as scripts/demo does (100 km/h, 2 fps,
--mode both, here with synchronous loading so the run is deterministic), and check the acceptance:
the perspective hides part of the route; the deformed view shows >= 99 % on average and >= 95 % in
every frame, with no side violations or fold-overs and at most 1.5 times the perspective jitter;
its summary agrees with its frames and report.html with metrics.json (among others: the frames
where the deformed view shows less than the perspective view, listed). Then the demo's own start,
asynchronous on a cold cache: frames that draw nothing while tiles load are unknown, not 100 %,
left out and counted, and labelled so in the frames; the exit status follows the stated share.

    synthetic_test.py SYNTH_EXE BAKE_EXE DRIVE_EXE SCRATCH_DIR
"""
import json
import os
import shutil
import subprocess
import sys

from checks import (EXIT_UNTRUSTED_DRIVE, frame_image_problems, occlusion_free_problems, report, report_problems,
                    summary_problems)


def run(args, expect=(0,)):
    done = subprocess.run(args, capture_output=True, text=True)
    if done.returncode not in expect:
        raise SystemExit(f"{os.path.basename(args[0])} exited {done.returncode}: {done.stderr.strip()[-2000:]}")
    return done.stdout, done.returncode


def main():
    synth, bake, drive, scratch = sys.argv[1:5]
    shutil.rmtree(scratch, ignore_errors=True)
    os.makedirs(scratch)
    region, tiles, out = (os.path.join(scratch, d) for d in ("region", "tiles", "drive"))
    run([synth, "--out", region])
    run([bake, "--dem", os.path.join(region, "dem.tif"), "--roads", os.path.join(region, "roads.osm"), "--out", tiles])
    route = json.load(open(os.path.join(region, "routes.json")))["routes"][0]
    ends = ["--from-node", str(route["start_node"]), "--to-node", str(route["end_node"])]
    line, code = run([drive, "--tiles", tiles, *ends, "--speed", "100", "--fps", "2", "--mode", "both", "--synchronous",
                      "--no-video", "--no-frames", "--out", out])
    print(line.strip())
    metrics = json.load(open(os.path.join(out, "metrics.json")))
    summary = metrics["summary"]
    p = summary["perspective"]

    checks = {}
    checks["the perspective view hides part of the pass road"] = (
        [] if p["route_visible_fraction_min"] < 0.9 else [f"worst perspective frame {p['route_visible_fraction_min']:.4f}"])
    checks["occlusion-free acceptance on the synthetic pass road"] = occlusion_free_problems(metrics, "pass road")
    checks["summary and report"] = summary_problems(metrics, code) + report_problems(
        os.path.join(out, "report.html"), metrics, stills=False)

    # The demo's start: asynchronous, frames written.
    start = os.path.join(scratch, "start")
    line, code = run([drive, "--tiles", tiles, *ends, "--speed", "100", "--fps", "2", "--mode", "both", "--no-video",
                      "--max-frames", "12", "--out", start], expect=(0, EXIT_UNTRUSTED_DRIVE))
    first = json.load(open(os.path.join(start, "metrics.json")))
    s = first["summary"]
    print(f"asynchronous start: {s['frames_without_terrain']} of {s['frames']} frames drew no terrain, "
          f"{s['frames_with_missing_tiles']} had tiles missing; exit {code}")
    problems = summary_problems(first, code) + report_problems(os.path.join(start, "report.html"), first, stills=True)
    for f in first["frames"][:3]:
        problems += frame_image_problems(os.path.join(start, "frames", f"{f['index']:05d}.png"), f,
                                         ["perspective", "occlusion_free"])
    checks["asynchronous start: empty frames unknown, left out, labelled"] = problems
    return report(checks)


if __name__ == "__main__":
    sys.exit(main())
