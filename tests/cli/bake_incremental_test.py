#!/usr/bin/env python3
"""Incremental re-bakes of clearroute-bake on real data (bake/fingerprint_tile.h, keep_tiles.h).

usage: bake_incremental_test.py BAKE_EXE DEM ROADS_OSM_XML SCRATCH

Bakes Andorra with its roads (A). Then, for an edit of one road (one node of one way moved by
about 55 m, in a copy of the OSM XML) and for an edit of the DEM (a 5 x 5 block of posts raised by
100 m, in a copy of the .hgt):
  * bakes the edited inputs from scratch (B), the oracle;
  * copies A (with its mtimes) and re-bakes it with the edited inputs and --resume;
  * checks that the re-baked directory is byte-identical to B, that the tile files it rewrote
    (inode or mtime changed) are exactly those whose bytes differ between A and B, that these
    are few and not none, and that every other tile kept its inode and mtime.
Last, re-bakes with --resume and a smaller --bbox and checks that the directory then holds
exactly the files tileset.json lists (tiles outside the bbox removed), keeping the level-0 tiles
that read the same."""
import filecmp
import json
import os
import pathlib
import re
import shutil
import subprocess
import sys


def tree(root: pathlib.Path) -> dict:
    return {str(p.relative_to(root)): p for p in sorted(root.rglob("*")) if p.is_file()}


def stats(root: pathlib.Path) -> dict:
    return {name: (p.stat().st_ino, p.stat().st_mtime_ns) for name, p in tree(root).items()}


def differing(a: pathlib.Path, b: pathlib.Path) -> set:
    ta, tb = tree(a), tree(b)
    names = set(ta) | set(tb)
    return {n for n in names if n not in ta or n not in tb or not filecmp.cmp(ta[n], tb[n], shallow=False)}


def listed(tileset: pathlib.Path) -> set:
    doc = json.loads(tileset.read_text())
    out, stack = set(), [doc["root"]]
    while stack:
        node = stack.pop()
        if "content" in node:
            out.add(node["content"]["uri"])
        stack.extend(node.get("children", []))
    return out


def edit_road(src: pathlib.Path, dst: pathlib.Path) -> str:
    """Moves the middle node of the first long way whose middle node no other way uses."""
    text = src.read_text()
    ways = re.findall(r'<way id="(\d+)"[^>]*>(.*?)</way>', text, re.S)
    uses = {}
    for _, body in ways:
        for ref in re.findall(r'<nd ref="(\d+)"', body):
            uses[ref] = uses.get(ref, 0) + 1
    for way, body in ways:
        refs = re.findall(r'<nd ref="(\d+)"', body)
        if len(refs) < 9 or 'k="highway"' not in body:
            continue
        middle = refs[len(refs) // 2]
        if uses[middle] != 1:
            continue
        pattern = re.compile(r'(<node id="' + middle + r'" lat=")([-0-9.]+)(")')
        match = pattern.search(text)
        if not match:
            continue
        moved = f"{float(match.group(2)) + 0.0005:.7f}"
        dst.write_text(text[: match.start(2)] + moved + text[match.end(2):])
        return f"node {middle} of way {way}"
    raise SystemExit("no way to edit in " + str(src))


def edit_dem(src: pathlib.Path, dst: pathlib.Path) -> str:
    """Raises a 5 x 5 block of posts near the middle of an SRTM3 tile by 100 m (big-endian int16)."""
    data = bytearray(src.read_bytes())
    side = int(round((len(data) // 2) ** 0.5))
    for r in range(600, 605):
        for c in range(600, 605):
            k = 2 * (r * side + c)
            v = int.from_bytes(data[k:k + 2], "big", signed=True)
            if v != -32768:
                data[k:k + 2] = (v + 100).to_bytes(2, "big", signed=True)
    dst.write_bytes(bytes(data))
    return "posts (600..604, 600..604)"


def bake(exe, dem, roads, out, *extra):
    return subprocess.run([exe, "--dem", str(dem), "--roads", str(roads), "--out", str(out), "--no-progress", *extra],
                          check=True, capture_output=True, text=True)


def main() -> int:
    exe, dem, roads, scratch = sys.argv[1], pathlib.Path(sys.argv[2]), pathlib.Path(sys.argv[3]), pathlib.Path(sys.argv[4])
    shutil.rmtree(scratch, ignore_errors=True)
    scratch.mkdir(parents=True)
    failures = []
    a = scratch / "a"
    bake(exe, dem, roads, a)
    tiles_a = {n for n in tree(a) if n.startswith("tiles/")}

    edited_roads = scratch / "roads_edit.osm"
    what_road = edit_road(roads, edited_roads)
    (scratch / "dem_edit").mkdir()
    edited_dem = scratch / "dem_edit" / dem.name  # SRTM files are placed by their name
    what_dem = edit_dem(dem, edited_dem)

    for label, what, new_dem, new_roads in [("road", what_road, dem, edited_roads), ("dem", what_dem, edited_dem, roads)]:
        b = scratch / f"b_{label}"
        bake(exe, new_dem, new_roads, b)
        changed = {n for n in differing(a, b) if n.startswith("tiles/")}
        inc = scratch / f"incremental_{label}"
        shutil.copytree(a, inc, copy_function=shutil.copy2)  # keeps mtimes
        before = stats(inc)
        result = bake(exe, new_dem, new_roads, inc, "--resume")
        after = stats(inc)
        rewritten = {n for n in after if n.startswith("tiles/") and before.get(n) != after[n]}
        print(f"{label} edit ({what}): {len(changed)} of {len(tiles_a)} tiles differ from the first bake, "
              f"{len(rewritten)} rewritten; {result.stdout.strip().splitlines()[0] if result.stdout.strip() else ''}")
        problems = differing(b, inc)
        if problems:
            failures.append((label, f"the re-bake differs from a bake from scratch: {sorted(problems)[:5]}"))
        if not changed:
            failures.append((label, "the edit changed no tile (the test edits nothing)"))
        if len(changed) > len(tiles_a) // 4:
            failures.append((label, f"{len(changed)} tiles changed: the edit reaches too far"))
        if rewritten != changed:
            failures.append((label, f"rewritten tiles {sorted(rewritten - changed)[:5]} were not changed, "
                                    f"changed tiles {sorted(changed - rewritten)[:5]} were not rewritten"))
        level0 = [n for n in changed if n.startswith("tiles/0/")]
        if not level0:
            failures.append((label, "no level-0 tile changed"))
        if label == "road" and any(not n.startswith("tiles/0/") for n in changed):
            failures.append((label, f"coarse tiles changed with a road: {sorted(changed)[:5]} (roads stay at level 0)"))
        if label == "dem" and not any(not n.startswith("tiles/0/") for n in changed):
            failures.append((label, "no pyramid ancestor changed with the DEM"))

    # A smaller bbox: the directory holds exactly what tileset.json lists.
    small = scratch / "incremental_road"
    before = stats(small)
    bake(exe, dem, edited_roads, small, "--resume", "--bbox", "1.50,42.48,1.62,42.60")
    files = {n for n in tree(small)}
    tiles = {n for n in files if n.startswith("tiles/")}
    if tiles != listed(small / "tileset.json"):
        failures.append(("bbox", f"tiles on disk and in tileset.json differ: {sorted(tiles ^ listed(small / 'tileset.json'))[:5]}"))
    if len(tiles) >= len(tiles_a):
        failures.append(("bbox", f"the smaller bbox kept {len(tiles)} of {len(tiles_a)} tiles"))
    after = stats(small)
    kept = [n for n in after if n.startswith("tiles/0/") and before.get(n) == after[n]]
    print(f"bbox: {len(tiles)} tiles listed and on disk, {len(kept)} level-0 tiles kept untouched")
    if not kept:
        failures.append(("bbox", "no level-0 tile was kept"))

    for check, message in failures:
        print(f"FAIL ({check}): {message}")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
