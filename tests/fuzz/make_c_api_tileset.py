#!/usr/bin/env python3
"""The tileset the C API's fuzz harness opens (fuzz_c_api.cpp, CLEARROUTE_FUZZ_TILESET): the
synthetic region (clearroute-synth) baked coarsely, at 200 m in 16-cell tiles (10 x 10 tiles of
3.2 km, with its roads and routing graph), so each fuzz input's frames stay cheap.

usage: make_c_api_tileset.py SYNTH_EXE BAKE_EXE DIR   (writes DIR/region and DIR/tiles)"""
import pathlib
import subprocess
import sys


def main() -> int:
    synth, bake, out = sys.argv[1], sys.argv[2], pathlib.Path(sys.argv[3])
    region = out / "region"
    subprocess.run([synth, "--out", str(region)], check=True, stdout=subprocess.DEVNULL)
    subprocess.run([bake, "--dem", str(region / "dem.tif"), "--roads", str(region / "roads.osm"), "--out",
                    str(out / "tiles"), "--grid", "200", "--tile-cells", "16", "--no-progress", "-q"], check=True)
    print(out / "tiles")
    return 0


if __name__ == "__main__":
    sys.exit(main())
