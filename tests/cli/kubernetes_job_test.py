#!/usr/bin/env python3
"""The Kubernetes Jobs of a sharded bake (deploy/kubernetes/*.yaml; README "Sharded bakes"), checked
without a cluster: each parses as YAML and has the fields Kubernetes requires of a batch/v1 Job
(names valid DNS-1123 labels, a pod template with containers that have a name and an image,
restartPolicy Never or OnFailure, every volumeMount backed by a volume); the shards' Job is an
Indexed Job whose completions equal the plan's --shards and whose command passes
JOB_COMPLETION_INDEX as --shard; the three steps name the same plan file; and every option their
commands give exists in that clearroute-bake subcommand's --help.

usage: kubernetes_job_test.py DEPLOY_DIR BAKE_EXE"""
import pathlib
import re
import subprocess
import sys

import yaml

from checks import report

DNS_LABEL = re.compile(r"^[a-z0-9]([-a-z0-9]{0,61}[a-z0-9])?$")


def job_problems(name: str, doc: dict) -> list:
    problems = []
    if doc.get("apiVersion") != "batch/v1" or doc.get("kind") != "Job":
        return [f"{name}: not a batch/v1 Job"]
    meta = doc.get("metadata", {})
    if not DNS_LABEL.match(str(meta.get("name", ""))):
        problems.append(f"{name}: metadata.name {meta.get('name')!r} is not a DNS-1123 label")
    pod = doc.get("spec", {}).get("template", {}).get("spec", {})
    if pod.get("restartPolicy") not in ("Never", "OnFailure"):
        problems.append(f"{name}: a Job's pods need restartPolicy Never or OnFailure")
    containers = pod.get("containers") or []
    if not containers:
        problems.append(f"{name}: no containers")
    volumes = {v.get("name") for v in pod.get("volumes", [])}
    for c in containers:
        if not DNS_LABEL.match(str(c.get("name", ""))) or not c.get("image"):
            problems.append(f"{name}: a container needs a DNS-1123 name and an image: {c.get('name')!r}")
        for m in c.get("volumeMounts", []):
            if m.get("name") not in volumes:
                problems.append(f"{name}: volumeMount {m.get('name')!r} has no volume")
            if not str(m.get("mountPath", "")).startswith("/"):
                problems.append(f"{name}: mountPath must be absolute")
    return problems


def command_words(doc: dict) -> list:
    """The clearroute-bake words of the Job's first container, from its command (sh -c or direct)."""
    c = doc["spec"]["template"]["spec"]["containers"][0]
    words = list(c.get("command", [])) + list(c.get("args", []))
    if words[:2] == ["sh", "-c"]:
        words = words[2].replace('"', "").split()
    if words and words[0] == "exec":
        words = words[1:]
    return words


def option_value(words: list, option: str):
    return words[words.index(option) + 1] if option in words else None


def main() -> int:
    deploy, bake = pathlib.Path(sys.argv[1]), sys.argv[2]
    problems = []
    jobs = {}
    for path in sorted(deploy.glob("*.yaml")):
        for doc in yaml.safe_load_all(path.read_text()):
            problems += job_problems(path.name, doc)
            words = command_words(doc)
            if len(words) < 2 or words[0] != "clearroute-bake":
                problems.append(f"{path.name}: the command is not clearroute-bake SUBCOMMAND: {words}")
                continue
            jobs[words[1]] = (path.name, doc, words)
    if set(jobs) != {"plan", "tiles", "merge"}:
        problems.append(f"expected the Jobs plan, tiles and merge, found {sorted(jobs)}")
        return report({"the Jobs of a sharded bake": problems})
    tiles = jobs["tiles"][1]["spec"]
    if tiles.get("completionMode") != "Indexed" or not isinstance(tiles.get("completions"), int):
        problems.append("the tiles Job must be completionMode: Indexed with a number of completions")
    elif str(tiles["completions"]) != option_value(jobs["plan"][2], "--shards"):
        problems.append(f"the tiles Job's completions {tiles['completions']} differ from the plan's --shards "
                        f"{option_value(jobs['plan'][2], '--shards')}")
    if option_value(jobs["tiles"][2], "--shard") != "$JOB_COMPLETION_INDEX":
        problems.append("the tiles Job must pass $JOB_COMPLETION_INDEX as --shard")
    plans = {option_value(jobs["plan"][2], "--out"), option_value(jobs["tiles"][2], "--plan"),
             option_value(jobs["merge"][2], "--plan")}
    if len(plans) != 1 or None in plans:
        problems.append(f"the three steps do not name one plan file: {plans}")
    for sub, (name, _, words) in jobs.items():
        # plan takes every option of the main command too (they fall through to it).
        helps = subprocess.run([bake, sub, "--help"], capture_output=True, text=True).stdout
        if sub == "plan" or sub in ("tiles", "merge"):
            helps += subprocess.run([bake, "--help"], capture_output=True, text=True).stdout
        for w in words[2:]:
            if w.startswith("--") and not re.search(r"(?<![\w-])" + re.escape(w) + r"(?![\w-])", helps):
                problems.append(f"{name}: clearroute-bake {sub} has no option {w}")
    return report({"the Jobs of a sharded bake (deploy/kubernetes)": problems})


if __name__ == "__main__":
    sys.exit(main())
