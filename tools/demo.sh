#!/usr/bin/env bash
# Set-up, build, then the main job. For now: the lens table of the built-in PAL calibration and its
# valid-region mask, then one rendered frame of the built-in room. (Later: generate a PALVIO-like
# sequence and run the VIO on it.)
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
