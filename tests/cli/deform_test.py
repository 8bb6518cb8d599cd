#!/usr/bin/env python3
"""clearroute-drive --mode both on the Andorra bake: the occlusion-free view against the baseline.

usage: deform_test.py DRIVE_EXE TILESET_DIR ROUTES_JSON SCRATCH NODE VALIDATOR_JS

Checks:
  1. on the first 3 km of route 1, metrics.json holds the documented per-view fields, every frame
     has zero side violations and zero fold-overs, the deformed view shows more of the route than
     the perspective one, and the report and side-by-side frames are written; every 100th frame
     is also solved by the variational solver (--solver variational), which must not hide more;
     the summary agrees with the frames, report.html with metrics.json (both views in their own
     colours, the frames below the perspective view, the worst frames of each view one per
     stretch, labelled stills), and the side-by-side frames carry each view's label and, where the
     terrain hid the route, its ghost;
  2. --export-glb-every writes valid glTF (Khronos validator) holding the deformed terrain, the
     route as a LINES primitive and a camera node equal to the frame's camera;
  3. acceptance on routes 1, 3 and 4 at one frame per second (the full 10 fps drives are in the
     README): occlusion-free visibility >= 99 % on average, no side violations or fold-overs,
     jitter at most 1.5 times the perspective animation's, and at least 95 % in every frame.
"""
import json
import math
import os
import shutil
import struct
import subprocess
import sys

from checks import frame_image_problems, occlusion_free_problems, report, report_problems, summary_problems, worst_frames


def drive(exe, tiles, out, route, *extra):
    args = [exe, "--tiles", tiles, "--from-node", str(route["start"]["node"]), "--to-node", str(route["end"]["node"]),
            "--out", out, "--synchronous", "--no-video", "--mode", "both", *extra]
    run = subprocess.run(args, capture_output=True, text=True, timeout=3600)
    if run.returncode != 0:
        raise RuntimeError(f"clearroute-drive failed ({run.returncode}): {run.stderr.strip()}")
    with open(os.path.join(out, "metrics.json")) as f:
        return json.load(f), run.stdout


def glb_json(path):
    with open(path, "rb") as f:
        data = f.read()
    magic, version, length = struct.unpack_from("<III", data, 0)
    chunk_length, chunk_type = struct.unpack_from("<II", data, 12)
    assert magic == 0x46546C67 and chunk_type == 0x4E4F534A, f"{path}: not a GLB"
    return json.loads(data[20:20 + chunk_length])


def main() -> int:
    exe, tiles, routes_json, scratch, node, validator = sys.argv[1:7]
    shutil.rmtree(scratch, ignore_errors=True)
    os.makedirs(scratch)
    routes = json.load(open(routes_json))["routes"]
    checks = {}

    # 1. The first 3 km of route 1, with frames and GLB snapshots.
    out = os.path.join(scratch, "part")
    m, summary = drive(exe, tiles, out, routes[0], "--end-m", "3000", "--fps", "2", "--export-glb-every", "100",
                       "--solver", "variational", "--variational-every", "100")
    print(summary.strip())
    problems = []
    s = m["summary"]
    for mode in ("perspective", "occlusion_free"):
        for key in ("route_visible_fraction_mean", "route_visible_fraction_min", "jitter_px_median"):
            if key not in s.get(mode, {}):
                problems.append(f"summary.{mode}.{key} missing")
    for f in m["frames"]:
        n = f["occlusion_free"]
        for key in ("route_visible_fraction", "terrain_drawn", "hidden_stretches", "jitter_px", "timings_ms"):
            if key not in n:
                problems.append(f"frames[{f['index']}].occlusion_free.{key} missing")
        for stage in ("select", "cdt", "springs", "mba_fit", "mba_eval", "blend"):
            if stage not in n.get("timings_ms", {}):
                problems.append(f"frames[{f['index']}].occlusion_free.timings_ms.{stage} missing")
        if n.get("side_violations", 0) != 0 or n.get("fold_overs", 0) != 0:
            problems.append(f"frame {f['index']}: {n.get('side_violations')} side violations, {n.get('fold_overs')} fold-overs")
        if "landmark_displacement_px" in n and n["landmark_displacement_px"]["max"] < n["landmark_displacement_px"]["median"]:
            problems.append(f"frame {f['index']}: displacement max below median")
        if "route_visible_fraction" not in f.get("perspective", {}):
            problems.append(f"frames[{f['index']}].perspective.route_visible_fraction missing")
    if not s["occlusion_free"]["route_visible_fraction_mean"] > s["perspective"]["route_visible_fraction_mean"]:
        problems.append(f"the deformed view does not show more of the route: {s['occlusion_free']} vs {s['perspective']}")
    if s["deform_errors"] != 0:
        problems.append(f"{s['deform_errors']} deformation errors")
    for name in ("report.html", "frames/00000.png"):
        if not os.path.exists(os.path.join(out, name)):
            problems.append(f"{name} not written")
    checks["metrics of both views"] = problems

    # 1a. The summary, the report and the frames' labels and ghosts.
    problems = summary_problems(m, 0) + report_problems(os.path.join(out, "report.html"), m, stills=True)
    for i in worst_frames(m["frames"], "perspective", 2, 500) + worst_frames(m["frames"], "occlusion_free", 1, 500):
        problems += frame_image_problems(os.path.join(out, "frames", f"{i:05d}.png"), m["frames"][i],
                                         ["perspective", "occlusion_free"])
    checks["summary, report and labelled frames"] = problems

    # 1b. The variational solver's frames on the same drive (Degener & Klein 2009).
    problems = []
    v = s.get("variational", {})
    if v.get("frames") != (len(m["frames"]) + 99) // 100 or v.get("failed") != 0:
        problems.append(f"variational summary: {v}")
    for f in m["frames"][::100]:
        vf = f.get("variational", {})
        if "route_visible_fraction" not in vf or "energies_after" not in vf:
            problems.append(f"frames[{f['index']}].variational incomplete: {vf}")
        elif vf["route_visible_fraction"] + 1e-9 < vf["route_visible_fraction_before"]:
            problems.append(f"frame {f['index']}: the variational solve hid more of the route")
        if not os.path.exists(os.path.join(out, "frames", f"variational_{f['index']:05d}.png")):
            problems.append(f"frame {f['index']}: no variational image")
    checks["variational frames"] = problems

    # 2. The GLB snapshots: valid, with LINES, and a camera equal to the frame's.
    problems = []
    glbs = sorted(os.listdir(os.path.join(out, "glb")))
    if len(glbs) != (len(m["frames"]) + 99) // 100:
        problems.append(f"{len(glbs)} GLB files for {len(m['frames'])} frames every 100")
    run = subprocess.run([node, validator, os.path.join(out, "glb")], capture_output=True, text=True)
    if run.returncode != 0:
        problems.append(f"validator: {run.stdout.strip()} {run.stderr.strip()}")
    doc = glb_json(os.path.join(out, "glb", glbs[0]))
    modes = [p.get("mode", 4) for mesh in doc["meshes"] for p in mesh["primitives"]]
    if 1 not in modes or 4 not in modes:
        problems.append(f"expected triangles and LINES primitives, got modes {sorted(set(modes))}")
    cams = [n for n in doc["nodes"] if "camera" in n]
    if len(cams) != 1:
        problems.append("expected one camera node")
    else:
        cam = doc["cameras"][cams[0]["camera"]]["perspective"]
        frame_cam = m["frames"][0]["camera"]
        # The node matrix maps camera -> glTF world (x east, y up, z south; glb_write.h): its
        # translation is the frame's eye.
        eye = frame_cam["eye"]
        t = cams[0]["matrix"][12:15]
        if max(abs(t[0] - eye[0]), abs(t[1] - eye[2]), abs(t[2] + eye[1])) > 1e-3:
            problems.append(f"camera node translation {t} is not the eye {eye}")
        yfov = 2 * math.atan(1 / frame_cam["projection"][5])
        if abs(yfov - cam["yfov"]) > 1e-6:
            problems.append(f"camera yfov {cam['yfov']} != {yfov}")
    checks["GLB snapshots"] = problems

    # 3. Acceptance on routes 1, 3 and 4 at one frame per second.
    problems = []
    for index in (0, 2, 3):
        route = routes[index]
        a, line = drive(exe, tiles, os.path.join(scratch, f"route{index + 1}"), route, "--fps", "1", "--no-frames")
        p, n = a["summary"]["perspective"], a["summary"]["occlusion_free"]
        print(f"route {index + 1} ({route['name']}): {a['summary']['frames']} frames; perspective mean "
              f"{p['route_visible_fraction_mean']:.4f} min {p['route_visible_fraction_min']:.4f}; occlusion-free "
              f"mean {n['route_visible_fraction_mean']:.4f} min {n['route_visible_fraction_min']:.4f}; jitter "
              f"{n['jitter_px_median']:.3f} px vs {p['jitter_px_median']:.3f} px; deformation {n['deform_ms_median']:.2f} ms")
        problems += occlusion_free_problems(a, f"route {index + 1}") + summary_problems(a, 0)
    checks["acceptance on routes 1, 3, 4"] = problems

    # 4. The view object's classic pipeline (the floor over the keyframes made before it, no
    # per-frame repair, the metric's fixed 2 m bias) against the tool before the view object
    # (tests/data/golden, baked in tile format 2): the perspective view's samples frame for frame
    # the same, their visibility the same up to tile format 4's other tiling (tiles on the grid
    # anchored to the CRS origin: other terrain at the draw radius; measured: 12-19 % of the frames,
    # by at most 1.7 pp, means within 0.03 pp); the occlusion-free view the same up to the
    # arithmetic that changed with it (our triangulation numbers its vertices in another order, the
    # floor's worst case is sampled), which moves a few marginal samples.
    problems = []
    golden = json.load(open(os.path.join(os.path.dirname(__file__), "..", "data", "golden", "route_visibility_1fps.json")))
    for index in (0, 2, 3):
        a, _ = drive(exe, tiles, os.path.join(scratch, f"classic{index + 1}"), routes[index], "--fps", "1", "--no-frames",
                     "--floor-range", "made", "--no-repair", "--depth-slope-bias", "0")
        rows = golden["routes"][str(index + 1)]
        if len(rows) != len(a["frames"]):
            problems.append(f"route {index + 1}: {len(a['frames'])} frames, the golden drive had {len(rows)}")
            continue
        differing, worst, sums = 0, 0.0, [0.0, 0.0]
        persp_differing, persp_worst, persp_sum = 0, 0.0, 0.0
        for f, (ps, pv, ns, nv) in zip(a["frames"], rows):
            p, n = f["perspective"], f["occlusion_free"]
            if p["route_visible_fraction"] is None or n["route_visible_fraction"] is None or ps == 0 or ns == 0:
                problems.append(f"route {index + 1} frame {f['index']}: unknown visibility (golden {pv}/{ps}, {nv}/{ns})")
                continue
            if p["route_samples"] != ps:
                problems.append(f"route {index + 1} frame {f['index']}: perspective {p['route_samples']} samples, "
                                f"golden {ps}")
            d = p["route_visible_fraction"] - pv / ps
            persp_sum += d
            if round(p["route_visible_fraction"] * p["route_samples"]) != pv:
                persp_differing += 1
                persp_worst = max(persp_worst, abs(d))
            now, then = n["route_visible_fraction"], nv / ns
            sums[0] += now
            sums[1] += then
            if abs(now - then) > 1e-9:
                differing += 1
                worst = max(worst, abs(now - then))
        print(f"route {index + 1} classic: {differing} of {len(rows)} occlusion-free frames differ from the golden "
              f"drive, by at most {100 * worst:.2f} pp; means {sums[0] / len(rows):.5f} vs {sums[1] / len(rows):.5f}; "
              f"perspective: {persp_differing} frames differ, by at most {100 * persp_worst:.2f} pp, mean "
              f"{100 * persp_sum / len(rows):+.3f} pp")
        if persp_differing > 0.25 * len(rows) or persp_worst > 0.02 or abs(persp_sum) / len(rows) > 5e-4:
            problems.append(f"route {index + 1}: the perspective view differs from the golden drive in {persp_differing} "
                            f"frames (at most 25 %), by up to {100 * persp_worst:.2f} pp (at most 2), mean "
                            f"{100 * persp_sum / len(rows):+.3f} pp (at most 0.05)")
        if differing > 0.03 * len(rows) or worst > 0.02 or abs(sums[0] - sums[1]) / len(rows) > 1e-4:
            problems.append(f"route {index + 1}: {differing} occlusion-free frames differ (at most 3 %), by up to "
                            f"{100 * worst:.2f} pp (at most 2), means {sums[0] / len(rows):.5f} vs {sums[1] / len(rows):.5f}")
    checks["classic pipeline against the tool before the view object"] = problems

    return report(checks)


if __name__ == "__main__":
    sys.exit(main())
