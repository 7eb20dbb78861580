#!/usr/bin/env bash
# The layering check must catch each kind of violation: builds a tiny tree per rule and expects
# layering_test.sh to fail on it (and to pass on a clean tree).
set -u
here=$(cd "$(dirname "$0")" && pwd)
tmp=$(mktemp -d); trap 'rm -rf "$tmp"' EXIT
expect() {  # expect PASS|FAIL FILE CONTENT
  rm -rf "$tmp/t"; mkdir -p "$tmp/t/vio" "$tmp/t/render" "$tmp/t/scenes" "$tmp/t/sim/camera"
  mkdir -p "$tmp/t/$(dirname "$2")"; printf '%s\n' "$3" > "$tmp/t/$2"
  if "$here/layering_test.sh" "$tmp/t" >/dev/null; then got=PASS; else got=FAIL; fi
  [ "$got" = "$1" ] || { echo "selftest: $2 with '$3': expected $1, got $got"; exit 1; }
}
expect PASS vio/a.cpp '#include "sim/camera/camera.h"'
expect FAIL vio/a.cpp '#include "render/renderer.h"'
expect FAIL vio/a.cpp '#include "trajectories/spline.h"'
expect FAIL vio/a.cpp '#include "sim/sequence/generate.h"'
expect PASS vio/a.cpp '#include "sim/io/euroc.h"'
expect PASS vio/a.cpp '#include <opengv/types.hpp>'
expect FAIL vio/a.cpp '#include "sim/imu/imu_model.h"'
expect FAIL vio/a.cpp '#include "eval/track_score.h"'
expect FAIL eval/a.cpp '#include "vio/frontend/tracker.h"'
expect PASS eval/a.cpp '#include "sim/sequence/config.h"'
expect FAIL tools/a.cpp '#include <opengv/types.hpp>'
expect FAIL render/a.cpp '#include "sim/camera/camera.h"'
expect PASS render/a.cpp '#include <embree3/rtcore.h>'
expect FAIL sim/camera/a.cpp '#include <embree3/rtcore.h>'
expect FAIL tools/a.cpp '#include <OpenEXR/ImfRgbaFile.h>'
expect PASS scenes/a.cpp '#include <tiny_gltf.h>'
expect FAIL render/a.cpp '#include "tiny_gltf.h"'
expect FAIL sim/camera/a.cpp '#include "scenes/scene.h"'
expect PASS trajectories/a.cpp '#include "sim/imu/imu_model.h"'
expect FAIL trajectories/a.cpp '#include "render/renderer.h"'
expect FAIL trajectories/a.cpp '#include "sim/sequence/config.h"'
expect FAIL sim/imu/a.cpp '#include "trajectories/spline.h"'
expect PASS sim/rosbag/a.cpp '#include <rosbag/bag.h>'
expect FAIL sim/sequence/a.cpp '#include <rosbag/bag.h>'
expect FAIL sim/rosbag/a.cpp '#include "sim/sequence/config.h"'
echo "layering selftest: ok"
