"""The CLI tests' one way of reporting: named checks, each with the problems it found; and their
scratch directory and routes."""
import json
import os
import shutil


def report(checks: dict) -> int:
    """Prints ok/FAIL per check with its problems; returns the process exit code (1 if any failed)."""
    failed = 0
    for name, problems in checks.items():
        print(("ok   " if not problems else "FAIL ") + name)
        for problem in problems:
            print("     ", problem)
        failed += bool(problems)
    print(f"{len(checks) - failed} passed, {failed} failed")
    return 1 if failed else 0


def fresh_directory(path: str) -> str:
    """Empties (or makes) a test's scratch directory; returns it."""
    shutil.rmtree(path, ignore_errors=True)
    os.makedirs(path)
    return path


def andorra_route(routes_json: str, index: int) -> dict:
    """Route `index` (0-based) of routes.json: name, start and end nodes."""
    with open(routes_json) as f:
        return json.load(f)["routes"][index]


# Issue 5's acceptance of the occlusion-free view, per drive (metrics.json "summary"): the route
# ahead visible >= 99 % on average and >= 95 % in every frame, no side violations or fold-overs,
# temporal jitter at most 1.5 times the perspective animation's.
MEAN_VISIBLE_MIN = 0.99
FRAME_VISIBLE_MIN = 0.95
JITTER_RATIO_MAX = 1.5
# And in every frame the deformed view shows at least as much of the route as the plain
# perspective view of the same frame, give or take this much (a fraction of the samples).
FRAME_BELOW_PERSPECTIVE_MAX = 0.005


def occlusion_free_problems(metrics: dict, label: str) -> list:
    """The acceptance's failures for one `--mode both` drive (its metrics.json), each prefixed with `label`."""
    summary = metrics["summary"]
    p, n = summary["perspective"], summary["nonperspective"]
    problems = []
    below = [(f["index"], f["perspective"]["route_visible_fraction"], f["nonperspective"]["route_visible_fraction"])
             for f in metrics["frames"]
             if f["perspective"]["route_samples"] > 0 and f["nonperspective"]["route_samples"] > 0 and
             f["nonperspective"]["route_visible_fraction"] <
             f["perspective"]["route_visible_fraction"] - FRAME_BELOW_PERSPECTIVE_MAX]
    if below:
        shown = ", ".join(f"{i} ({a:.3f} -> {b:.3f})" for i, a, b in below[:6])
        problems.append(f"{label}: {len(below)} frames show less of the route than the perspective view: {shown}")
    if n["route_visible_fraction_mean"] < MEAN_VISIBLE_MIN:
        problems.append(f"{label}: mean visibility {n['route_visible_fraction_mean']:.4f} < {MEAN_VISIBLE_MIN}")
    if n["route_visible_fraction_min"] < FRAME_VISIBLE_MIN:
        problems.append(f"{label}: worst frame {n['route_visible_fraction_min']:.4f} < {FRAME_VISIBLE_MIN}")
    if n["side_violations_max"] != 0 or n["fold_overs_max"] != 0:
        problems.append(f"{label}: side violations {n['side_violations_max']}, fold-overs {n['fold_overs_max']}")
    if n["jitter_px_median"] > JITTER_RATIO_MAX * p["jitter_px_median"]:
        problems.append(f"{label}: jitter {n['jitter_px_median']:.3f} > {JITTER_RATIO_MAX} x {p['jitter_px_median']:.3f}")
    return problems
