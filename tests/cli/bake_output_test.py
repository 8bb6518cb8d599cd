#!/usr/bin/env python3
"""A tile directory always holds one consistent bake (bake/lock_output.h, bake/publish_bake.h,
bake/keep_tiles.h), on the synthetic region (clearroute-synth, baked at 100 m in 16-cell tiles:
400 tiles, a few seconds on one thread):

1. two bakes into one directory at once, with different settings: the second fails at once
   (exit 8, one line naming the directory), the first's result is whole and verifies (inspect);
2. a bake with other settings killed (SIGKILL) halfway over a previous bake: the previous
   tileset.json, routing graph and every tile are unchanged and verify; --resume then keeps the
   killed bake's finished tiles and completes it;
3. --resume after one texture byte of a tile is flipped bakes that tile again;
4. the fsync and RENAME_EXCHANGE path runs (strace counts the calls; a power loss itself cannot
   be tested here).

usage: bake_output_test.py SYNTH_EXE BAKE_EXE SCRATCH"""
import hashlib
import json
import pathlib
import re
import shutil
import signal
import subprocess
import sys
import time

OUTPUT_UNWRITABLE, BAD_DATA = 8, 9


def files(root: pathlib.Path) -> dict:
    return {str(p.relative_to(root)): hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(root.rglob("*")) if p.is_file()}


def landmark_spacing(out: pathlib.Path) -> float:
    tileset = json.loads((out / "tileset.json").read_text())
    return tileset["extras"]["clearroute"]["bake"]["terrain_landmarks"]["min_spacing_m"]


def main() -> int:
    synth, bake, scratch = sys.argv[1], sys.argv[2], pathlib.Path(sys.argv[3])
    shutil.rmtree(scratch, ignore_errors=True)
    scratch.mkdir(parents=True)
    subprocess.run([synth, "--out", str(scratch / "region")], check=True, capture_output=True)
    out = scratch / "out"
    staged = scratch / ".out.staging" / "tiles"
    base = [bake, "--dem", str(scratch / "region" / "dem.tif"), "--roads", str(scratch / "region" / "roads.osm"),
            "--out", str(out), "--grid", "100", "--tile-cells", "16", "--no-progress"]
    problems = []

    def inspect(what: str) -> None:
        r = subprocess.run([bake, "inspect", str(out)], capture_output=True, text=True, timeout=120)
        if r.returncode != 0:
            problems.append(f"{what}: inspect exits {r.returncode}: {r.stderr.strip()}")

    def start(*args: str) -> subprocess.Popen:
        return subprocess.Popen([*base, "--threads", "1", *args], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                text=True)

    def wait_for_staged(proc: subprocess.Popen, count: int) -> int:
        deadline = time.time() + 120
        while time.time() < deadline and proc.poll() is None:
            n = len(list(staged.rglob("*.glb"))) if staged.exists() else 0
            if n >= count:
                return n
            time.sleep(0.01)
        problems.append(f"the bake finished (or stalled) before {count} tiles were staged")
        return 0

    # 1. Two bakes at once.
    first = start("--landmark-spacing", "100")
    wait_for_staged(first, 20)
    began = time.time()
    second = subprocess.run([*base, "--landmark-spacing", "200"], capture_output=True, text=True, timeout=120)
    seconds = time.time() - began
    running = first.poll() is None
    first_out, first_err = first.communicate(timeout=300)
    if second.returncode != OUTPUT_UNWRITABLE or "another clearroute-bake (pid" not in second.stderr \
            or str(out) not in second.stderr or len(second.stderr.strip().splitlines()) != 1:
        problems.append(f"the second bake: expected exit 8 and one line naming {out}, got {second.returncode}: "
                        f"{second.stderr.strip()}")
    if not running or seconds > 10:
        problems.append(f"the second bake did not fail at once ({seconds:.1f} s; first still running: {running})")
    print(f"1. second bake: exit {second.returncode} after {seconds:.2f} s: {second.stderr.strip()}")
    if first.returncode != 0:
        problems.append(f"the first bake failed: {first_err.strip()}")
    inspect("after two bakes at once")
    if landmark_spacing(out) != 100:
        problems.append("the tileset is not the first bake's")
    tiles = len(list((out / "tiles").rglob("*.glb")))  # every level
    tileset = json.loads((out / "tileset.json").read_text())
    listed, nodes = 0, [tileset["root"]]  # content tiles of every level of the pyramid
    while nodes:
        node = nodes.pop()
        listed += "content" in node
        nodes += node.get("children", [])
    if tiles != listed:
        problems.append(f"{tiles} tiles in the directory, {listed} in the tileset")

    # 2. A bake with other settings killed halfway over the previous bake.
    before = files(out)
    killed = start("--landmark-spacing", "200")
    staged_at_kill = wait_for_staged(killed, tiles // 3)
    killed.send_signal(signal.SIGKILL)
    killed.communicate()
    after = files(out)
    if after != before:
        changed = sorted(k for k in set(before) | set(after) if before.get(k) != after.get(k))
        problems.append(f"the killed bake changed the previous bake: {changed[:5]}")
    inspect("after a bake was killed over it")
    print(f"2. killed after {staged_at_kill}/{tiles} staged tiles; previous bake unchanged: {after == before}")
    resumed = subprocess.run([*base, "--landmark-spacing", "200", "--resume"], capture_output=True, text=True,
                             timeout=300)
    kept = re.search(r"\((\d+) written, (\d+) kept[;)]", resumed.stdout)
    if resumed.returncode != 0 or not kept or not staged_at_kill <= int(kept[2]) < tiles:
        problems.append(f"--resume after the kill: expected at least {staged_at_kill} kept: {resumed.stdout.strip()}"
                        f" {resumed.stderr.strip()}")
    print(f"   resumed: {kept[0] if kept else resumed.stdout.strip()}")
    inspect("after the resumed bake")
    if landmark_spacing(out) != 200:
        problems.append("the resumed bake was not published")
    if (scratch / ".out.staging").exists() or list(scratch.rglob("*.partial")) or (out / ".tiles.journal").exists():
        problems.append("a staging directory, journal or temporary file is left after the bake")

    # 3. --resume after one texture byte of a tile is flipped.
    tile = sorted((out / "tiles" / "0").glob("*.glb"))[len(list((out / "tiles" / "0").glob("*.glb"))) // 2]
    original = tile.read_bytes()
    flipped = bytearray(original)
    flipped[original.index(b"IDAT") + 12] ^= 1
    tile.write_bytes(bytes(flipped))
    broken = subprocess.run([bake, "inspect", str(out)], capture_output=True, text=True, timeout=120)
    if broken.returncode != BAD_DATA:
        problems.append(f"inspect did not notice the flipped byte (exit {broken.returncode})")
    again = subprocess.run([*base, "--landmark-spacing", "200", "--resume"], capture_output=True, text=True,
                           timeout=300)
    if again.returncode != 0 or f"(1 written, {tiles - 1} kept;" not in again.stdout:
        problems.append(f"--resume after a flipped byte: expected 1 written: {again.stdout.strip()}")
    if tile.read_bytes() != original:
        problems.append("the re-baked tile differs from the original")
    inspect("after resuming over a flipped byte")
    print(f"3. flipped byte: inspect exit {broken.returncode}; resume: {again.stdout.splitlines()[0]}")

    # 4. The durable path runs: each tile and file fsync'ed, the directories too, one exchange.
    can_trace = shutil.which("strace") and subprocess.run(["strace", "-qq", "-e", "trace=none", "true"],
                                                          capture_output=True).returncode == 0
    if can_trace:
        traced = subprocess.run(["strace", "-f", "-qq", "-e", "trace=fsync,renameat2", *base, "--threads", "1",
                                 "--landmark-spacing", "150"], capture_output=True, text=True, timeout=300)
        fsyncs = len(re.findall(r"\bfsync\(", traced.stderr))
        exchanges = len(re.findall(r"renameat2\(.*RENAME_EXCHANGE", traced.stderr))
        print(f"4. strace: {fsyncs} fsync calls for {tiles} tiles, {exchanges} RENAME_EXCHANGE")
        if traced.returncode != 0 or fsyncs < tiles + 5 or exchanges != 1:
            problems.append(f"expected at least {tiles + 5} fsync calls and one RENAME_EXCHANGE: {fsyncs}, {exchanges}")
        inspect("after the traced bake")
    else:
        print("4. skipped: no strace, or tracing is not permitted here (scripts/setup installs strace)")

    for p in problems:
        print(f"FAIL: {p}")
    print("all checks passed" if not problems else f"{len(problems)} problems")
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())
