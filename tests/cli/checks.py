"""The CLI tests' one way of reporting (named checks, each with the problems it found), the comparison
of two bake directories file by file, and the checks every clearroute-drive test shares: the acceptance of the occlusion-free view, the summary against
the frames, report.html against metrics.json, and the labels and ghost in the written frames; and their
scratch directory and routes."""
import base64
import bisect
import filecmp
import html.parser
import json
import os
import pathlib
import re
import shutil
import struct
import zlib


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


def tree(root: pathlib.Path) -> dict:
    """Every file under root, by its path relative to root."""
    return {str(p.relative_to(root)): p for p in sorted(root.rglob("*")) if p.is_file()}


def same_tree(a: pathlib.Path, b: pathlib.Path) -> list:
    """The problems that keep two directories from being byte-identical, file by file."""
    ta, tb = tree(a), tree(b)
    problems = []
    if set(ta) != set(tb):
        problems.append(f"file sets differ: only in {a}: {sorted(set(ta) - set(tb))[:5]}, "
                        f"only in {b}: {sorted(set(tb) - set(ta))[:5]}")
    for name in sorted(set(ta) & set(tb)):
        if not filecmp.cmp(ta[name], tb[name], shallow=False):
            problems.append(f"{name} differs")
    return problems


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
# clearroute-drive's exit status when its outputs are written but its measurements cannot be
# trusted (cli/exit_codes.h UntrustedDrive).
EXIT_UNTRUSTED_DRIVE = 13
VIEWS = ("perspective", "occlusion_free")


def measured(frame: dict, view: str):
    """The view's visible fraction in this frame when it counts in the means (known, no tile missing), else None."""
    v = frame.get(view, {}).get("route_visible_fraction")
    return v if v is not None and frame["tiles_complete"] else None


def occlusion_free_problems(metrics: dict, label: str) -> list:
    """The acceptance's failures for one `--mode both` drive (its metrics.json), each prefixed with `label`."""
    summary = metrics["summary"]
    p, n = summary["perspective"], summary["occlusion_free"]
    problems = []
    below = [(f["index"], measured(f, "perspective"), measured(f, "occlusion_free")) for f in metrics["frames"]
             if measured(f, "perspective") is not None and measured(f, "occlusion_free") is not None and
             measured(f, "occlusion_free") < measured(f, "perspective") - FRAME_BELOW_PERSPECTIVE_MAX]
    if below:
        shown = ", ".join(f"{i} ({a:.3f} -> {b:.3f})" for i, a, b in below[:6])
        problems.append(f"{label}: {len(below)} frames show less of the route than the perspective view: {shown}")
    if n["route_visible_fraction_mean"] is None:
        return problems + [f"{label}: no frame of the occlusion-free view was measured"]
    if n["route_visible_fraction_mean"] < MEAN_VISIBLE_MIN:
        problems.append(f"{label}: mean visibility {n['route_visible_fraction_mean']:.4f} < {MEAN_VISIBLE_MIN}")
    if n["route_visible_fraction_min"] < FRAME_VISIBLE_MIN:
        problems.append(f"{label}: worst frame {n['route_visible_fraction_min']:.4f} < {FRAME_VISIBLE_MIN}")
    if n["side_violations_max"] != 0 or n["fold_overs_max"] != 0:
        problems.append(f"{label}: side violations {n['side_violations_max']}, fold-overs {n['fold_overs_max']}")
    if n["jitter_px_median"] > JITTER_RATIO_MAX * p["jitter_px_median"]:
        problems.append(f"{label}: jitter {n['jitter_px_median']:.3f} > {JITTER_RATIO_MAX} x {p['jitter_px_median']:.3f}")
    return problems


def summary_problems(metrics: dict, returncode: int) -> list:
    """metrics.json's summary against its own frames: each view's mean and minimum over exactly the
    measured frames (null when there are none), the counts of frames left out, unknown visibility
    wherever no terrain was drawn, the problems and the exit status they give."""
    s, frames = metrics["summary"], metrics["frames"]
    problems = []
    views = [v for v in VIEWS if v in s]
    if "nonperspective" in s or any("nonperspective" in f for f in frames):
        problems.append("the old key 'nonperspective' is still written")
    for view in views:
        values = [measured(f, view) for f in frames]
        values = [v for v in values if v is not None]
        mean = sum(values) / len(values) if values else None
        low = min(values) if values else None
        got = s[view]
        for key, want in (("route_visible_fraction_mean", mean), ("route_visible_fraction_min", low)):
            if (got[key] is None) != (want is None) or (want is not None and abs(got[key] - want) > 1e-9):
                problems.append(f"summary.{view}.{key} {got[key]} != {want} over the measured frames")
        unknown = sum(1 for f in frames if f[view]["route_visible_fraction"] is None)
        no_terrain = sum(1 for f in frames if not f[view]["terrain_drawn"])
        if (got["frames_measured"], got["frames_unknown"], got["frames_without_terrain"]) != (len(values), unknown,
                                                                                                no_terrain):
            problems.append(f"summary.{view}: measured/unknown/without terrain {got['frames_measured']}/"
                            f"{got['frames_unknown']}/{got['frames_without_terrain']} != {len(values)}/{unknown}/{no_terrain}")
        for f in frames:
            v = f[view]
            if not v["terrain_drawn"] and v["route_visible_fraction"] is not None:
                problems.append(f"frame {f['index']}: {view} drew no terrain but reports {v['route_visible_fraction']}")
                break
    main = "occlusion_free" if "occlusion_free" in s else "perspective"
    if (s["route_visible_fraction_mean"], s["route_visible_fraction_min"]) != (
            s[main]["route_visible_fraction_mean"], s[main]["route_visible_fraction_min"]):
        problems.append(f"summary's main view is not the {main} view")
    missing = sum(1 for f in frames if not f["tiles_complete"])
    if missing != s["frames_with_missing_tiles"] or any(bool(f["missing_tiles"]) == f["tiles_complete"] for f in frames):
        problems.append(f"frames_with_missing_tiles {s['frames_with_missing_tiles']} != {missing}")
    no_terrain = sum(1 for f in frames if any(not f[v]["terrain_drawn"] for v in views))
    if no_terrain != s["frames_without_terrain"]:
        problems.append(f"frames_without_terrain {s['frames_without_terrain']} != {no_terrain}")
    untrusted = no_terrain > s["max_no_terrain_share"] * len(frames) or s["tile_errors"] > 0
    if untrusted != bool(s["problems"]):
        problems.append(f"problems {s['problems']} with {no_terrain} of {len(frames)} frames without terrain "
                        f"and {s['tile_errors']} tile errors")
    if returncode != (EXIT_UNTRUSTED_DRIVE if s["problems"] else 0):
        problems.append(f"exit status {returncode} with problems {s['problems']}")
    return problems


def percent(v):
    """A fraction as the report prints it (drive_report.h percentText)."""
    if v is None:
        return "unknown"
    text = f"{100 * v:.1f}"
    return ("99.9" if v < 1 and text == "100.0" else text) + " %"


def worst_frames(frames: list, view: str, count: int, separation_m: float) -> list:
    """An independent reading of the report's rule: the measured frames that are the lowest of all
    measured frames closer than separation_m along the route (of equal ones the earliest), lowest
    first (ties: the earlier frame), at most `count`."""
    kept = sorted((f["distance_m"], f["index"], measured(f, view)) for f in frames if measured(f, view) is not None)
    distances = [d for d, _, _ in kept]
    worst = []
    for d, i, v in kept:
        lo = bisect.bisect_right(distances, d - separation_m)
        hi = bisect.bisect_left(distances, d + separation_m)
        if all(v < v2 or (v == v2 and i <= i2) for _, i2, v2 in kept[lo:hi]):
            worst.append((v, i))
    return [i for _, i in sorted(worst)[:count]]


class _Page(html.parser.HTMLParser):
    """Every element with its attributes, its text, the enclosing svg's class and the section (the last h2's id)."""
    VOID = {"img", "input", "meta", "br", "link"}

    def __init__(self):
        super().__init__(convert_charrefs=True)
        self.elements, self.stack, self.section, self.svg, self.style = [], [], None, None, ""

    def handle_starttag(self, tag, attrs):
        e = {"tag": tag, "attrs": dict(attrs), "text": "", "section": self.section, "svg": self.svg}
        if tag == "h2":
            self.section = e["attrs"].get("id")
            e["section"] = self.section
        if tag == "svg":
            self.svg = e["attrs"].get("class")
        self.elements.append(e)
        if tag not in self.VOID:
            self.stack.append(e)

    def handle_startendtag(self, tag, attrs):
        self.elements.append({"tag": tag, "attrs": dict(attrs), "text": "", "section": self.section, "svg": self.svg})

    def handle_endtag(self, tag):
        while self.stack:
            e = self.stack.pop()
            if e["tag"] == "svg":
                self.svg = None
            if e["tag"] == tag:
                break

    def handle_data(self, data):
        for e in self.stack:
            e["text"] += data
            if e["tag"] == "style":
                self.style += data


def _frame_ranges(elements, tag, cls, svg):
    out = set()
    for e in elements:
        if e["tag"] == tag and e["attrs"].get("class") == cls and e["svg"] == svg:
            out.update(range(int(e["attrs"]["data-first"]), int(e["attrs"]["data-last"]) + 1))
    return out


def report_problems(report_path: str, metrics: dict, stills: bool, separation_m: float = 500, worst: int = 5) -> list:
    """report.html against metrics.json: one offline file (no scripts, no links out, stills embedded as
    PNG data), both y ranges with the toggle, labelled km and time axes, each view in its own colour,
    frames left out marked, the frames below the perspective view listed, the worst frames one per
    stretch, each still labelled with its frame, km and both views' fractions."""
    text = open(report_path, encoding="utf-8").read()
    page = _Page()
    page.feed(text)
    els, frames = page.elements, metrics["frames"]
    by_index = {f["index"]: f for f in frames}
    views = [v for v in VIEWS if v in metrics["summary"]]
    problems = []
    if any(e["tag"] == "script" for e in els):
        problems.append("the report has a script")
    for e in els:
        for k, v in e["attrs"].items():
            if v and re.match(r"(https?:)?//", v):
                problems.append(f"<{e['tag']} {k}={v[:60]}> points outside the file")
    imgs = [e for e in els if e["tag"] == "img"]
    for e in imgs:
        src = e["attrs"].get("src", "")
        if not src.startswith("data:image/png;base64,") or not base64.b64decode(src[22:]).startswith(b"\x89PNG"):
            problems.append(f"an image is not embedded PNG data: {src[:60]}")
    # The toggle and the two ranges.
    if not any(e["tag"] == "input" and e["attrs"].get("id") == "full-range" and e["attrs"].get("type") == "checkbox"
               for e in els) or not any(e["tag"] == "label" and e["attrs"].get("for") == "full-range" for e in els):
        problems.append("no labelled 0-100 % toggle")
    if "#full-range:checked~.chart.full{display:block}" not in page.style or ".chart.full{display:none}" not in page.style:
        problems.append("the toggle does not switch the charts")
    for svg, ticks in (("range-50", [f"{v} %" for v in range(50, 101, 10)]), ("range-0", [f"{v} %" for v in range(0, 101, 20)])):
        got = [e["text"] for e in els if e["svg"] == svg and e["attrs"].get("class") == "y-tick"]
        if got != ticks:
            problems.append(f"{svg}: y ticks {got}, expected {ticks}")
        labels = " | ".join(e["text"] for e in els if e["svg"] == svg and e["attrs"].get("class") == "axis-label")
        if "distance along the route (km)" not in labels or "time" not in labels or "route visible" not in labels:
            problems.append(f"{svg}: axis labels {labels!r}")
        km = [float(e["text"]) for e in els if e["svg"] == svg and e["attrs"].get("class") == "x-tick"]
        d0, d1 = frames[0]["distance_m"] / 1000, frames[-1]["distance_m"] / 1000
        if len(km) < 2 or any(k < d0 - 1e-9 or k > d1 + 1e-9 for k in km) or km != sorted(km):
            problems.append(f"{svg}: km ticks {km} outside {d0:.3f}-{d1:.3f} km")
        times = [e["text"] for e in els if e["svg"] == svg and e["attrs"].get("class") == "t-tick"]
        if not times or not all(re.fullmatch(r"\d+(:\d\d)+", t) for t in times):
            problems.append(f"{svg}: time ticks {times}")
        # Each view in its own colour, the legend's.
        strokes = {}
        for view in views:
            cls = view.replace("_", "-")
            lines = [e for e in els if e["svg"] == svg and e["tag"] == "polyline" and e["attrs"].get("class") == cls]
            colour = re.search(r"\." + cls + r"\{color:(#[0-9a-f]{6})\}", page.style)
            if any(measured(f, view) is not None for f in frames) and not lines:
                problems.append(f"{svg}: no {cls} series")
            if colour is None or any(e["attrs"]["stroke"] != colour.group(1) for e in lines):
                problems.append(f"{svg}: the {cls} series is not in its legend's colour")
            strokes[view] = colour.group(1) if colour else None
            if not any(e["tag"] == "span" and e["attrs"].get("class") == cls and e["text"] == cls for e in els):
                problems.append(f"no legend entry for {cls}")
        if len(set(strokes.values())) != len(strokes):
            problems.append(f"{svg}: views share a colour {strokes}")
        # Frames left out, marked.
        missing = {f["index"] for f in frames if not f["tiles_complete"]}
        if _frame_ranges(els, "rect", "missing", svg) != missing:
            problems.append(f"{svg}: bands of missing tiles {sorted(_frame_ranges(els, 'rect', 'missing', svg))[:10]} "
                            f"!= {sorted(missing)[:10]}")
        unknown = {f["index"] for f in frames if any(f[v]["route_visible_fraction"] is None for v in views)}
        if _frame_ranges(els, "rect", "unknown", svg) != unknown:
            problems.append(f"{svg}: bands of unknown visibility != {sorted(unknown)[:10]}")
    # The frames below the perspective view, the largest drop first.
    if len(views) == 2:
        below = [(measured(f, "perspective") - measured(f, "occlusion_free"), f["index"]) for f in frames
                 if measured(f, "perspective") is not None and measured(f, "occlusion_free") is not None and
                 measured(f, "occlusion_free") < measured(f, "perspective")]
        want = [i for _, i in sorted(below, key=lambda b: (-b[0], b[1]))]
        rows = [int(e["attrs"]["data-frame"]) for e in els if e["tag"] == "tr" and "data-frame" in e["attrs"]]
        if rows != want[:200]:
            problems.append(f"frames below the perspective view listed {rows[:10]}, expected {want[:10]}")
        marks = {int(e["attrs"]["data-frame"]) for e in els if e["tag"] == "path" and e["attrs"].get("class") == "below"}
        if marks != set(want):
            problems.append("the chart does not mark every frame below the perspective view")
        if not any(e["tag"] == "h2" and e["attrs"].get("id") == "below-perspective" for e in els):
            problems.append("no list of the frames below the perspective view")
        print(f"report: {len(want)} frames where the occlusion-free view shows less than the perspective view")
    # The worst frames per view, one per stretch, and every still's caption.
    for view in views:
        section = "worst-" + view.replace("_", "-")
        figs = [e for e in els if e["tag"] == "figure" and e["section"] == section]
        got = [int(e["attrs"]["data-frame"]) for e in figs]
        want = [i for i in worst_frames(frames, view, worst, separation_m) if measured(by_index[i], view) < 1]
        if got != want:
            problems.append(f"{section}: frames {got}, expected one per stretch {want}")
        print(f"report: worst frames of the {view} view: " +
              ", ".join(f"{i} ({by_index[i]['distance_m'] / 1000:.2f} km, {percent(measured(by_index[i], view))})"
                        for i in got))
    for e in (e for e in els if e["tag"] == "figure"):
        f = by_index[int(e["attrs"]["data-frame"])]
        expect = [f"frame {f['index']} at {f['distance_m'] / 1000:.2f} km"]
        expect += [f"{v.replace('_', '-')} {percent(f[v]['route_visible_fraction'])}" for v in views]
        for part in expect:
            if part not in e["text"]:
                problems.append(f"still of frame {f['index']}: caption {e['text']!r} lacks {part!r}")
    has_img = sum(1 for e in imgs if e["section"] and e["section"].startswith("worst-"))
    if stills and has_img == 0 and any(measured(f, v) is not None for f in frames for v in views):
        problems.append("no stills embedded")
    if not stills and imgs:
        problems.append("stills without frames written")
    return problems


def read_png(path: str):
    """(width, height, rows of RGB bytes) of an 8-bit RGB PNG, as the drive writes them."""
    data = open(path, "rb").read()
    pos, idat = 8, b""
    while pos < len(data):
        n, kind = struct.unpack(">I4s", data[pos:pos + 8])
        body = data[pos + 8:pos + 8 + n]
        if kind == b"IHDR":
            width, height, depth, colour = struct.unpack(">IIBB", body[:10])
            assert (depth, colour) == (8, 2), f"{path}: not 8-bit RGB"
        elif kind == b"IDAT":
            idat += body
        pos += 12 + n
    raw, stride, rows, prev = zlib.decompress(idat), width * 3, [], bytearray(width * 3)
    for y in range(height):
        kind, line = raw[y * (stride + 1)], bytearray(raw[y * (stride + 1) + 1:(y + 1) * (stride + 1)])
        for i in range(stride):
            a = line[i - 3] if i >= 3 else 0
            b, c = prev[i], prev[i - 3] if i >= 3 else 0
            if kind == 1:
                line[i] = (line[i] + a) & 255
            elif kind == 2:
                line[i] = (line[i] + b) & 255
            elif kind == 3:
                line[i] = (line[i] + (a + b) // 2) & 255
            elif kind == 4:
                p = a + b - c
                pa, pb, pc = abs(p - a), abs(p - b), abs(p - c)
                line[i] = (line[i] + (a if pa <= pb and pa <= pc else b if pb <= pc else c)) & 255
        rows.append(bytes(line))
        prev = line
    return width, height, rows


# The ghost of the hidden route (runtime/tools/drive_labels.h GhostStyle) and the labels' text colour.
GHOST_RGB = (235, 80, 80)
WHITE_RGB = (255, 255, 255)


def frame_image_problems(png_path: str, frame: dict, views: list) -> list:
    """One written frame: each view's half has its label (white text in its bottom-left corner), the
    frame's position is in the bottom-right corner, and a view that hid route samples shows their
    ghost outside its label (one that hid none has no ghost colour at all)."""
    width, height, rows = read_png(png_path)
    half = width // len(views)
    problems = []

    def count(rgb, x0, x1, y0, y1, outside=None):
        n = 0
        want = bytes(rgb)
        for y in range(max(0, y0), min(height, y1)):
            row = rows[y]
            for x in range(max(0, x0), min(width, x1)):
                if row[3 * x:3 * x + 3] == want and not (outside and outside(x, y)):
                    n += 1
        return n

    for k, view in enumerate(views):
        x0 = k * half
        label = lambda x, y, x0=x0: x < x0 + 330 and y >= height - 110  # noqa: E731 (the label's corner)
        if count(WHITE_RGB, x0, x0 + 330, height - 110, height) < 200:
            problems.append(f"frame {frame['index']}: no label in the {view} half")
        v = frame[view]
        hidden = round(v["route_samples"] * (1 - v["route_visible_fraction"])) if v["route_visible_fraction"] is not None else 0
        ghost = count(GHOST_RGB, x0, x0 + half, 0, height, outside=label)
        if hidden >= 3 and ghost == 0:
            problems.append(f"frame {frame['index']}: the {view} view hid {hidden} samples but shows no ghost")
        if hidden == 0 and count(GHOST_RGB, x0, x0 + half, 0, height) > 0:
            problems.append(f"frame {frame['index']}: the {view} view hid nothing but shows a ghost")
    if count(WHITE_RGB, width - 300, width, height - 60, height) < 100:
        problems.append(f"frame {frame['index']}: no frame position in the bottom-right corner")
    return problems
