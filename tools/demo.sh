#!/usr/bin/env bash
# Set-up, build, then the main job: the lens table of the built-in PAL calibration and its mask, one
# rendered frame of the built-in room, then a short PALVIO-like sequence, its evaluation, and the VIO
# front end on it with every track scored against the exact ground truth. (Later: the full VIO.)
set -euo pipefail
cd "$(dirname "$0")/.."
tools/setup.sh
tools/build.sh
mkdir -p build/demo
echo
echo "== The built-in PAL camera (LF-VIO paper, 1280x960) =="
build/bin/palsim camera info
build/bin/palsim camera mask --out build/demo/pal_mask.png
echo
echo "== One frame of the built-in PALVIO-like room, 4 spp =="
build/bin/palsim render --spp 4 --out build/demo/pal_room.png --depth build/demo/pal_room_range.exr
echo
echo "== A 3 s PALVIO-like sequence (default config) =="
rm -rf build/demo/sequence
build/bin/palsim generate --out build/demo/sequence --duration 3
echo
echo "== Its ground truth scored against itself (ATE 0 by construction) =="
build/bin/palsim eval build/demo/sequence build/demo/sequence/groundtruth.tum
echo
echo "== The VIO front end on it, every track scored against the exact ground truth =="
build/bin/palsim vio track build/demo/sequence --out build/demo/tracks.csv --overlay build/demo/track_overlay
echo "tracks: build/demo/tracks.csv, overlays: build/demo/track_overlay/"
