#!/usr/bin/env python3
"""Determinism and resume of clearroute-bake on real data.

usage: bake_resume_test.py BAKE_EXE DEM REFERENCE_OUT SCRATCH [BAKE ARGS...]

REFERENCE_OUT is a finished bake of DEM (the ctest fixture). This test bakes DEM again and checks
that every output file is byte-identical; then starts a third bake, kills it (SIGKILL) once some
tiles are written (into its staging directory, bake/publish_bake.h), checks that no output
directory is left that a reader could mistake for output, resumes it with --resume, and checks
the result is byte-identical too."""
import os
import pathlib
import shutil
import signal
import subprocess
import sys
import time

from checks import same_tree


def main() -> int:
    exe, dem, reference, scratch = sys.argv[1], sys.argv[2], pathlib.Path(sys.argv[3]), pathlib.Path(sys.argv[4])
    extra = sys.argv[5:]  # further bake arguments, the same as the reference bake's
    shutil.rmtree(scratch, ignore_errors=True)
    scratch.mkdir(parents=True)
    failures = []  # (check, message)

    # 1. A second bake is byte-identical (different output directory, same inputs).
    again = scratch / "again"
    subprocess.run([exe, "--dem", dem, *extra, "--out", str(again), "--no-progress"], check=True, capture_output=True)
    failures += [("determinism", p) for p in same_tree(reference, again)]

    # 2. Kill a bake halfway, then resume.
    killed = scratch / "killed"
    staged = scratch / ".killed.staging" / "tiles"  # where a bake builds its tiles before publishing them
    proc = subprocess.Popen([exe, "--dem", dem, *extra, "--out", str(killed), "--no-progress", "--threads", "1"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    total = len(list((reference / "tiles").rglob("*.glb")))
    deadline = time.time() + 120
    while time.time() < deadline and proc.poll() is None:
        if len(list(staged.rglob("*.glb"))) >= total // 3:
            break
        time.sleep(0.02)
    if proc.poll() is not None:
        failures.append(("resume", "the bake finished before it could be killed"))
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    written = len(list(staged.rglob("*.glb")))
    print(f"killed after {written}/{total} tiles")
    if killed.exists():
        failures.append(("resume", "a killed bake left an output directory"))
    resumed = subprocess.run([exe, "--dem", dem, *extra, "--out", str(killed), "--no-progress", "--resume"],
                             check=True, capture_output=True, text=True)
    print(resumed.stdout.strip())
    if f"{written} kept" not in resumed.stdout:
        failures.append(("resume", f"--resume did not keep the {written} finished tiles: {resumed.stdout.strip()}"))
    leftovers = [p for p in scratch.rglob("*.partial")] + ([staged.parent] if staged.parent.exists() else [])
    if leftovers:
        failures.append(("resume", f"partial files or the staging directory left after resume: {leftovers[:3]}"))
    failures += [("resume", p) for p in same_tree(reference, killed)]

    for check, message in failures:
        print(f"FAIL ({check}): {message}")
    failed = len({check for check, _ in failures})
    print(f"{2 - failed} passed, {failed} failed")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
