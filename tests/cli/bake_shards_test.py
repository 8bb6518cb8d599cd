#!/usr/bin/env python3
"""Sharded bakes (clearroute-bake plan / tiles / merge; README "Sharded bakes") against the
single-process bake: every file of the merged directory byte-identical, for 1, 3 and 7 shards.

usage:
  bake_shards_test.py synthetic SYNTH_EXE BAKE_EXE SCRATCH
      the synthetic region (clearroute-synth) at 100 m in 16-cell tiles, baked once as one process;
      then the bad inputs, each one line naming the shard or file, its exit code, nothing written:
      --shard out of range, a plan edited by hand, a shard missing, a shard incomplete (no
      manifest), a shard of another plan (other roads), a shard whose inputs differ from the
      plan's, an input changed after the plan, a shard tile with one byte flipped.
  bake_shards_test.py andorra BAKE_EXE DEM ROADS REFERENCE SCRATCH
      REFERENCE is the single-process bake of DEM and ROADS (the ctest fixture)."""
import json
import pathlib
import shutil
import subprocess
import sys
import time

from checks import fresh_directory, report, same_tree, tree

USAGE, INPUT_MISSING, BAD_DATA = 2, 3, 9
TIMEOUT_S = 600


def run(cmd: list) -> subprocess.CompletedProcess:
    return subprocess.run([str(c) for c in cmd], capture_output=True, text=True, timeout=TIMEOUT_S)


def check(cmd: list) -> subprocess.CompletedProcess:
    r = run(cmd)
    if r.returncode != 0:
        raise RuntimeError(f"{' '.join(map(str, cmd))} exited {r.returncode}: {r.stderr.strip()}")
    return r


def sharded_bake(bake: str, inputs: list, shards: int, bake_dir: pathlib.Path, plan: pathlib.Path,
                 threads: int = 0) -> float:
    """plan, every shard's tiles, merge; returns the wall-clock seconds."""
    start = time.monotonic()
    extra = ["--threads", str(threads)] if threads > 0 else []
    check([bake, "plan", *inputs, "--shards", shards, "--bake-dir", bake_dir, "--out", plan, "-q"])
    for i in range(shards):
        check([bake, "tiles", "--plan", plan, "--shard", i, "--no-progress", "-q", *extra])
    check([bake, "merge", "--plan", plan, "--no-progress", "-q", *extra])
    return time.monotonic() - start


def byte_identity(bake: str, inputs: list, reference: pathlib.Path, scratch: pathlib.Path, threads: int = 0) -> dict:
    checks = {}
    for n in (1, 3, 7):
        out = scratch / f"sharded{n}"
        plan = scratch / f"plan{n}.json"
        seconds = sharded_bake(bake, inputs, n, out, plan, threads)
        p = json.loads(plan.read_text())
        land = [s["land_posts"] for s in p["shards"]]
        print(f"{n} shards (blocks of level {p['block_level']}, DEM posts with data per shard {land}): "
              f"plan + tiles + merge {seconds:.1f} s")
        checks[f"{n} shards: plan + tiles + merge byte-identical to the single bake"] = same_tree(reference, out)
    return checks


def expect_failure(checks: dict, what: str, cmd: list, code: int, mention: str, untouched: list) -> None:
    """Check `what`: the command exits `code` with one line on stderr naming `mention`, and the paths
    in `untouched` (files or directories, or absent) are as they were."""
    before = {str(p): (tree_bytes(p) if p.exists() else None) for p in untouched}
    r = run(cmd)
    problems = []
    lines = [l for l in r.stderr.splitlines() if l.strip()]
    if r.returncode != code:
        problems.append(f"exit {r.returncode}, expected {code}")
    if len(lines) != 1:
        problems.append(f"expected one line on stderr, got {len(lines)}: {lines}")
    elif mention not in lines[0]:
        problems.append(f"the message does not name {mention!r}: {lines[0]}")
    for p in untouched:
        now = tree_bytes(p) if p.exists() else None
        if now != before[str(p)]:
            problems.append(f"{p} was changed")
    if not problems:
        print(f"{what}: exit {code}: {lines[0]}")
    checks[what] = problems


def tree_bytes(root: pathlib.Path) -> dict:
    if root.is_file():
        return {"": root.read_bytes()}
    return {k: p.read_bytes() for k, p in tree(root).items()}


def bad_inputs(bake: str, region: pathlib.Path, scratch: pathlib.Path) -> dict:
    checks = {}
    roads = scratch / "roads.osm"
    shutil.copy(region / "roads.osm", roads)
    inputs = ["--dem", region / "dem.tif", "--roads", roads, "--grid", "100", "--tile-cells", "16"]
    out = scratch / "bad"
    plan = scratch / "bad-plan.json"
    staging = scratch / ".bad.staging"
    check([bake, "plan", *inputs, "--shards", "3", "--bake-dir", out, "--out", plan, "-q"])
    shard_dirs = [scratch / "bad.shards" / str(i) for i in range(3)]

    # --shard out of range.
    for index in ("3", "-1"):
        expect_failure(checks, f"--shard {index}", [bake, "tiles", "--plan", plan, "--shard", index], USAGE,
                       f"--shard {index}", [scratch / "bad.shards"])
    # A plan edited by hand: one tile moved to another shard.
    edited = scratch / "edited-plan.json"
    p = json.loads(plan.read_text())
    p["shards"][1]["tiles"].append(p["shards"][0]["tiles"].pop())
    edited.write_text(json.dumps(p, indent=1))
    for command in (["tiles", "--plan", edited, "--shard", "0"], ["merge", "--plan", edited]):
        expect_failure(checks, f"a plan edited by hand ({command[0]})", [bake, *command], BAD_DATA, "edited by hand",
                       [scratch / "bad.shards", out])

    # Shards 0 and 1 baked; shard 2 missing.
    for i in (0, 1):
        check([bake, "tiles", "--plan", plan, "--shard", i, "--no-progress", "-q"])
    expect_failure(checks, "a shard missing", [bake, "merge", "--plan", plan], INPUT_MISSING, "shard 2 of 3",
                   [out, staging, scratch / "bad.shards"])
    check([bake, "tiles", "--plan", plan, "--shard", 2, "--no-progress", "-q"])

    # Shard 1 incomplete: its manifest (written last) absent, as when it was killed.
    manifest = shard_dirs[1] / "manifest.json"
    saved = manifest.read_bytes()
    manifest.unlink()
    expect_failure(checks, "a shard incomplete", [bake, "merge", "--plan", plan], INPUT_MISSING,
                   "shard 1 of 3: incomplete", [out, staging, scratch / "bad.shards"])
    manifest.write_bytes(saved)

    # Shard 2's work directory from a plan of other inputs (a different road file, same settings).
    other_roads = scratch / "other-roads.osm"
    text = roads.read_text()
    other_roads.write_text(text.replace("</osm>", "<!-- another extract -->\n</osm>"))
    other_inputs = [other_roads if a == roads else a for a in inputs]
    other_plan = scratch / "other-plan.json"
    other_out = scratch / "other"
    check([bake, "plan", *other_inputs, "--shards", "3", "--bake-dir", other_out, "--out", other_plan, "-q"])
    check([bake, "tiles", "--plan", other_plan, "--shard", 2, "--no-progress", "-q"])
    shutil.move(str(shard_dirs[2]), str(scratch / "shard2-aside"))
    shutil.copytree(scratch / "other.shards" / "2", shard_dirs[2])
    expect_failure(checks, "a shard of another plan (other roads)", [bake, "merge", "--plan", plan], BAD_DATA,
                   "shard 2 of 3: baked from another plan", [out, staging, scratch / "bad.shards"])
    # The same shard with its manifest claiming this plan: its inputs still differ from the plan's.
    m = json.loads((shard_dirs[2] / "manifest.json").read_text())
    m["plan_sha256"] = json.loads(plan.read_text())["plan_sha256"]
    (shard_dirs[2] / "manifest.json").write_text(json.dumps(m, indent=1))
    expect_failure(checks, "a shard baked from other inputs", [bake, "merge", "--plan", plan], BAD_DATA,
                   "shard 2 of 3: baked from other inputs", [out, staging, scratch / "bad.shards"])
    shutil.rmtree(shard_dirs[2])
    shutil.move(str(scratch / "shard2-aside"), str(shard_dirs[2]))

    # An input changed after the plan: tiles and merge refuse it, naming the file.
    roads.write_text(text.replace("</osm>", "<!-- edited -->\n</osm>"))
    expect_failure(checks, "an input changed after the plan (tiles)",
                   [bake, "tiles", "--plan", plan, "--shard", "0"], BAD_DATA, str(roads),
                   [scratch / "bad.shards"])
    expect_failure(checks, "an input changed after the plan (merge)", [bake, "merge", "--plan", plan], BAD_DATA,
                   str(roads), [out, staging, scratch / "bad.shards"])
    roads.write_text(text)

    # A shard's tile with one byte flipped.
    tile = sorted((shard_dirs[0] / "tiles" / "0").glob("*.glb"))[0]
    data = bytearray(tile.read_bytes())
    data[len(data) // 2] ^= 0x01
    tile.write_bytes(bytes(data))
    expect_failure(checks, "a shard tile with one byte flipped", [bake, "merge", "--plan", plan], BAD_DATA,
                   f"tile 0/{tile.stem}.glb differs from its record", [out, staging, scratch / "bad.shards"])
    data[len(data) // 2] ^= 0x01
    tile.write_bytes(bytes(data))

    # Sound again: the merge publishes, and a shard's files are still there (hard links, not moves).
    r = run([bake, "merge", "--plan", plan, "--no-progress", "-q"])
    repaired = checks["the repaired shards merge, their files kept"] = []
    if r.returncode != 0:
        repaired.append(f"exit {r.returncode}: {r.stderr.strip()}")
    elif not (shard_dirs[0] / "manifest.json").exists() or not tile.exists():
        repaired.append("the merge removed shard files")
    # --resume and --layout cesium-terrain are single-process only.
    for flag in (["--resume"], ["--layout", "cesium-terrain"]):
        expect_failure(checks, f"plan {' '.join(flag)}", [bake, "plan", *inputs, *flag, "--shards", "2", "--bake-dir",
                       scratch / "never", "--out", scratch / "never.json"],
                       USAGE, flag[0], [scratch / "never", scratch / "never.json"])
    return checks


def main() -> int:
    mode = sys.argv[1]
    if mode == "synthetic":
        synth, bake, scratch = sys.argv[2], sys.argv[3], pathlib.Path(sys.argv[4])
        fresh_directory(str(scratch))
        check([synth, "--out", scratch / "region"])
        region = scratch / "region"
        inputs = ["--dem", region / "dem.tif", "--roads", region / "roads.osm", "--grid", "100", "--tile-cells", "16"]
        reference = scratch / "single"
        check([bake, *inputs, "--out", reference, "--no-progress", "-q"])
        checks = byte_identity(bake, inputs, reference, scratch)
        checks.update(bad_inputs(bake, region, scratch))
    elif mode == "andorra":
        bake, dem, roads, reference, scratch = sys.argv[2:7]
        scratch = pathlib.Path(fresh_directory(scratch))
        checks = byte_identity(bake, ["--dem", dem, "--roads", roads], pathlib.Path(reference), scratch)
    else:
        print(__doc__, file=sys.stderr)
        return 2
    return report(checks)


if __name__ == "__main__":
    sys.exit(main())
