#!/usr/bin/env bash
# Set-up, build, then the main job. For now: the lens table of the built-in PAL calibration and its
# valid-region mask. (Later: generate a PALVIO-like sequence and run the VIO on it.)
set -euo pipefail
cd "$(dirname "$0")/.."
tools/setup.sh
tools/build.sh
mkdir -p build/demo
echo
echo "== The built-in PAL camera (LF-VIO paper, 1280x960) =="
build/bin/palsim camera info
build/bin/palsim camera mask --out build/demo/pal_mask.png
