#!/usr/bin/env python3
"""The tileset the C API's fuzz harness opens (fuzz_c_api.cpp, CLEARROUTE_FUZZ_TILESET): a tiny
scene, so that each fuzz input's frames and keyframes stay cheap. The synthetic region
(clearroute-synth) baked at its 50 m grid in 16-cell tiles, only the tiles that meet a 0.01 x
0.005 degree box on the pass's hairpins (BBOX): two level-0 tiles of 800 m and their level-1
parent, the region's routing graph, roads and landmarks. Its ENU origin is the box's centre; the
scene spans about 1.6 km east-west and 0.8 km north-south of it.

usage: make_c_api_tileset.py SYNTH_EXE BAKE_EXE DIR   (writes DIR/region and DIR/tiles)"""
import pathlib
import subprocess
import sys

# west, south, east, north (WGS84 degrees): the 0.01 x 0.005 degree box of the synthetic region
# with the most road nodes (96, on the hairpins of route 1).
BBOX = "1.715,42.273,1.725,42.278"


def main() -> int:
    synth, bake, out = sys.argv[1], sys.argv[2], pathlib.Path(sys.argv[3])
    region = out / "region"
    subprocess.run([synth, "--out", str(region)], check=True, stdout=subprocess.DEVNULL)
    subprocess.run([bake, "--dem", str(region / "dem.tif"), "--roads", str(region / "roads.osm"), "--out",
                    str(out / "tiles"), "--tile-cells", "16", "--bbox", BBOX, "--threads", "1", "--no-progress",
                    "-q"], check=True)
    print(out / "tiles")
    return 0


if __name__ == "__main__":
    sys.exit(main())
