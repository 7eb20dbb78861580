#!/usr/bin/env bash
# Set-up, build, then the main job end to end: the built-in PAL camera and one rendered frame of the
# built-in room; a 15 s PALVIO-like sequence; the in-tree VIO on it, scored against the exact ground
# truth (ATE/RPE, initialization, biases, velocity, timing) with its report; the same trajectory
# through `palsim eval`; and the front end's tracks scored one by one.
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
echo "== A 15 s PALVIO-like sequence (the default config at 1 spp) =="
rm -rf build/demo/sequence build/demo/vio
build/bin/palsim generate config/sequences/palvio_demo.yaml --out build/demo/sequence --duration 15
echo
echo "== The VIO on it, scored against the exact ground truth, with its report =="
build/bin/palsim vio build/demo/sequence --out build/demo/vio/est.tum --report build/demo/vio/report
echo
echo "== The same trajectory through palsim eval (any estimator's TUM file is scored this way) =="
build/bin/palsim eval build/demo/sequence build/demo/vio/est.tum --plot build/demo/vio/eval.png
echo
echo "== The front end alone, every track scored against the exact ground truth =="
build/bin/palsim vio track build/demo/sequence --out build/demo/tracks.csv --overlay build/demo/track_overlay -q
echo
echo "VIO run: build/demo/vio/ (est.tum, frames.csv, init.csv, vio.yaml), report: build/demo/vio/report/index.html"
echo "tracks: build/demo/tracks.csv, overlays: build/demo/track_overlay/"
