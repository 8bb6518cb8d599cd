#!/usr/bin/env python3
"""A sharded bake on a real (one-node, localhost) Slurm cluster: scripts/slurm/submit-bake submits
the bake of DEM and ROADS as a 4-task array job plus the merge that depends on it; the test waits
for both (bounded), checks every task completed and the merged directory is byte-identical to
REFERENCE (the single-process bake, the ctest fixture), and stops every daemon it started
(slurm_cluster.py), also on failure.

Where Slurm cannot be started (packages missing, a daemon that does not come up) it skips (exit
77) with the reason, or fails when CI=true, as require_data.py does for missing data.

usage: bake_slurm_test.py SUBMIT_BAKE BAKE_EXE DEM ROADS REFERENCE SCRATCH"""
import os
import pathlib
import re
import subprocess
import sys
import time

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))
from checks import fresh_directory, report, same_tree  # noqa: E402
from slurm_cluster import SlurmCluster, SlurmUnavailable  # noqa: E402

SHARDS = 4
WAIT_S = 600
DONE = {"COMPLETED", "FAILED", "CANCELLED", "TIMEOUT", "NODE_FAIL", "OUT_OF_MEMORY", "PREEMPTED", "BOOT_FAIL", "DEADLINE"}


def job_states(cluster: SlurmCluster, job: str) -> list:
    """The states of a job's tasks (one for a plain job, one per array task)."""
    r = cluster.run(["scontrol", "-o", "show", "job", job])
    return re.findall(r"JobState=(\S+)", r.stdout) if r.returncode == 0 else []


def main() -> int:
    submit, bake, dem, roads, reference, scratch = sys.argv[1:7]
    scratch = pathlib.Path(fresh_directory(scratch))
    cluster = SlurmCluster(scratch / "slurm")
    try:
        cluster.start()
    except (SlurmUnavailable, OSError, subprocess.CalledProcessError) as e:
        cluster.stop()
        if os.environ.get("CI") == "true":
            print(f"Slurm could not be started (CI=true): {e}", file=sys.stderr)
            return 1
        print(f"Slurm could not be started, skipping: {e}")
        return 77
    jobs = []  # problems of the submission and of the jobs
    identical = ["not compared: the jobs did not complete"]
    try:
        out = scratch / "bake"
        env = dict(cluster.env, CLEARROUTE_BAKE=str(pathlib.Path(bake).resolve()))
        start = time.monotonic()
        r = subprocess.run([submit, "--shards", str(SHARDS), "--bake-dir", str(out), "--plan", str(scratch / "plan.json"),
                            "--", "--dem", dem, "--roads", roads], env=env, capture_output=True, text=True, timeout=300)
        if r.returncode != 0:
            jobs.append(f"submit-bake exited {r.returncode}: {r.stderr.strip()}")
            return report({"submit-bake": jobs})
        array, merge = r.stdout.split()
        print(f"submitted: array job {array} ({SHARDS} shards), merge job {merge} (afterok:{array})")
        deadline = time.monotonic() + WAIT_S
        while True:
            states = {"array": job_states(cluster, array), "merge": job_states(cluster, merge)}
            if len(states["array"]) >= SHARDS and states["merge"] and all(s in DONE for v in states.values() for s in v):
                break
            if time.monotonic() > deadline:
                jobs.append(f"the jobs did not finish in {WAIT_S} s: {states}")
                break
            time.sleep(1)
        print(f"jobs finished in {time.monotonic() - start:.1f} s: {states}")
        if any(s != "COMPLETED" for v in states.values() for s in v):
            logs = sorted((scratch / "bake.shards" / "logs").glob("*.out"))
            tails = "\n".join(f"--- {p.name}:\n" + p.read_text(errors="replace")[-600:] for p in logs)
            jobs.append(f"not every task completed: {states}\n{tails}")
        else:
            identical = same_tree(pathlib.Path(reference), out)
    finally:
        cluster.stop()
    return report({f"{SHARDS} shards as an array job and the dependent merge complete": jobs,
                   "the merged bake is byte-identical to the single bake": identical})


if __name__ == "__main__":
    sys.exit(main())
