#!/usr/bin/env python3
"""The command-line conventions every tool shares (cli/command_line.h, README "Tools"):
--version (the project version and the main libraries), --help, a misspelt option answered with
the closest one, every missing required option named at once, unknown values listing the valid
ones, one exit-code table (cli/exit_codes.h). Needs no data: every case fails before reading any.

usage: cli_conventions_test.py BAKE SYNTH PANORAMA DRIVE PROJECT_VERSION SCRATCH"""
import os
import shutil
import subprocess
import sys

from checks import report

OK, USAGE, INPUT_MISSING = 0, 2, 3


def run(exe, *args):
    return subprocess.run([exe, *args], capture_output=True, text=True, timeout=120)


def expect(problems, r, code, needle=None, stream="stderr", one_line=True):
    """Exit `code`; `needle` in the one stderr line (or in stdout)."""
    text = r.stderr if stream == "stderr" else r.stdout
    lines = [l for l in text.splitlines() if l.strip()]
    if r.returncode != code:
        problems.append(f"exit {r.returncode}, expected {code}: {r.stderr.strip()!r}")
    if stream == "stderr" and one_line and len(lines) != 1:
        problems.append(f"expected one line on stderr, got {lines}")
    if needle is not None and needle not in text:
        problems.append(f"{needle!r} not in {text.strip()!r}")


def main() -> int:
    bake, synth, panorama, drive, version, scratch = sys.argv[1:7]
    shutil.rmtree(scratch, ignore_errors=True)
    os.makedirs(scratch)
    missing_tiles = os.path.join(scratch, "no_such_tileset")
    out = os.path.join(scratch, "out")
    tools = {"clearroute-bake": (bake, ["GDAL", "PROJ", "libosmium", "Draco", "libcurl"]),
             "clearroute-synth": (synth, ["GDAL"]),
             "clearroute-panorama": (panorama, ["GDAL", "PROJ", "Draco", "libcurl"]),
             "clearroute-drive": (drive, ["Draco", "libcurl"])}
    checks = {}

    for name, (exe, libraries) in tools.items():
        problems = []
        r = run(exe, "--version")
        lines = r.stdout.splitlines()
        if r.returncode != OK or not lines or lines[0] != f"{name} {version}":
            problems.append(f"exit {r.returncode}, first line {lines[:1]}, expected '{name} {version}'")
        for lib in libraries:
            if not any(l.split()[:1] == [lib] and len(l.split()) == 2 for l in lines[1:]):
                problems.append(f"no '  {lib} VERSION' line: {lines}")
        if r.stderr:
            problems.append(f"stderr not empty: {r.stderr!r}")
        checks[f"{name} --version"] = problems

        problems = []
        r = run(exe, "--help")
        if r.returncode != OK or "--version" not in r.stdout:
            problems.append(f"--help: exit {r.returncode}, lists --version: {'--version' in r.stdout}")
        checks[f"{name} --help"] = problems

    # A misspelt option: the closest one, in the words.
    for name, exe, args, needle in [
            ("clearroute-bake", bake, ["--dme", "x.hgt", "--out", out], "unknown option --dme; did you mean --dem?"),
            ("clearroute-synth", synth, ["--otu", out], "unknown option --otu; did you mean --out?"),
            ("clearroute-panorama", panorama, ["--tiles", missing_tiles, "--look-a", "42.5,1.6"],
             "unknown option --look-a; did you mean --look-at?"),
            ("clearroute-drive", drive, ["--tiles", missing_tiles, "--frm-node", "1"],
             "unknown option --frm-node; did you mean --from-node?")]:
        problems = []
        expect(problems, run(exe, *args), USAGE, f"{name}: error: {needle}")
        checks[f"{name}: misspelt option"] = problems

    # Every missing required option, named at once.
    for name, exe, args, needle in [
            ("clearroute-bake", bake, [], "missing required options --dem and --out"),
            ("clearroute-bake inspect", bake, ["inspect"], "missing required option DIR"),
            ("clearroute-synth", synth, [], "missing required option --out"),
            ("clearroute-panorama", panorama, [],
             "missing required options --tiles or --dem, --eye, --look-at, --features and --out"),
            ("clearroute-panorama", panorama, ["--tiles", missing_tiles, "--features", "pistes"],
             "missing required options --eye, --look-at and --out"),
            ("clearroute-drive", drive, [],
             "missing required options --tiles, --out and --route FILE, --from and --to, or --from-node and --to-node"),
            ("clearroute-drive", drive, ["--tiles", missing_tiles, "--out", out, "--from-node", "1"],
             "missing required option --to-node")]:
        problems = []
        expect(problems, run(exe, *args), USAGE, needle)
        checks[f"{name}: missing options ({' '.join(args) or 'none'})"] = problems

    # Unknown values list the valid ones; aliases are accepted.
    drive_base = ["--tiles", missing_tiles, "--out", out, "--from-node", "1", "--to-node", "2"]
    pano_base = ["--tiles", missing_tiles, "--eye", "42.49,1.63,4200", "--look-at", "42.55,1.70", "--out", out]
    for label, exe, args, code, needle in [
            ("bake --road-classes primary,secondry", bake, ["--dem", "x.hgt", "--out", out, "--road-classes", "primary,secondry"],
             USAGE, "--road-classes: unknown value 'secondry' (did you mean 'secondary'?); valid values: motorway, "),
            ("panorama --features with an unknown kind", panorama, [*pano_base, "--features", "pistes,slopes"], USAGE,
             "--features: unknown value 'slopes'; valid values: route, roads, pistes, lifts"),
            ("drive --mode with an unknown view", drive, [*drive_base, "--mode", "perspectiv"], USAGE,
             "--mode: unknown value 'perspectiv' (did you mean 'perspective'?); valid values: perspective, "
             "occlusion-free, both"),
            ("drive --solver with an unknown solver", drive, [*drive_base, "--solver", "varitional"], USAGE,
             "valid values: landmark, variational"),
            # Accepted names get as far as the missing tileset: "input missing", not "internal error".
            ("drive --mode occlusion-free", drive, [*drive_base, "--mode", "occlusion-free"], INPUT_MISSING, missing_tiles),
            ("drive --mode nonperspective (alias)", drive, [*drive_base, "--mode", "nonperspective"], INPUT_MISSING,
             missing_tiles),
            ("drive with a missing tileset", drive, drive_base, INPUT_MISSING, "no tileset"),
            ("panorama with a missing tileset", panorama, [*pano_base, "--features", "pistes"], INPUT_MISSING,
             "no tileset.json"),
            # The panorama's usage errors all exit 2.
            ("panorama --eye without a height", panorama, [*pano_base[:2], "--eye", "42.49,1.63", *pano_base[4:],
                                                           "--features", "pistes"], USAGE, "--eye"),
            ("panorama with --tiles and --dem", panorama, [*pano_base, "--dem", "x.hgt", "--features", "pistes"], USAGE,
             "give either --tiles or --dem"),
            ("panorama --fov 200", panorama, [*pano_base, "--features", "pistes", "--fov", "200"], USAGE, "--fov"),
            ("panorama --region 4", panorama, [*pano_base, "--features", "pistes", "--region", "4"], USAGE, "--region"),
            ("panorama --border-taper 0.7", panorama, [*pano_base, "--features", "pistes", "--border-taper", "0.7"],
             USAGE, "borderTaperFraction"),
            ("synth --cells 0", synth, ["--out", out, "--cells", "0"], USAGE, "--cells must be 1 .. 50000")]:
        problems = []
        r = run(exe, *args)
        expect(problems, r, code, needle)
        if os.path.exists(out):
            problems.append("output was written")
        checks[label] = problems
    return report(checks)


if __name__ == "__main__":
    sys.exit(main())
