#!/usr/bin/env bash
# Checks the module layering (README "Layout"): fails, naming the file and line, if
#  - vio/ includes anything but the foundation it runs on (sim/camera, sim/io, sim/rosbag, common):
#    render/, scenes/, trajectories/, sim/sequence/, sim/imu/, eval/ or tools/ (it never sees ground truth)
#  - eval/ includes vio/ or tools/ (it scores plain files of any estimator)
#  - OpenGV outside vio/
#  - the foundation (sim/camera, sim/imu, sim/io) includes anything above it
#  - render/ includes anything from sim/
#  - trajectories/ includes anything but the foundation (render, scenes, sim/sequence, vio, tools)
#  - a file outside render/ includes Embree or OpenEXR, or outside scenes/ includes tinygltf
#  - a file outside sim/rosbag/ (and tests/) includes ROS headers.
# Usage: layering_test.sh REPO_ROOT
set -u
root=${1:?usage: layering_test.sh REPO_ROOT}
cd "$root" || exit 2
fail=0
src_files() { find "$@" -type f \( -name '*.h' -o -name '*.hpp' -o -name '*.cpp' -o -name '*.cc' \) 2>/dev/null; }
check() {  # check DESCRIPTION REGEX DIR...
  local what=$1 re=$2; shift 2
  local hits
  hits=$(src_files "$@" | xargs -r grep -nE "$re" 2>/dev/null)
  if [ -n "$hits" ]; then
    echo "layering violation: $what"
    echo "$hits" | sed 's/^/  /'
    fail=1
  fi
}
inc='^[[:space:]]*#[[:space:]]*include[[:space:]]*[<"]'
check "vio/ may include only sim/camera, sim/io, sim/rosbag and common (no render/, scenes/, trajectories/, sim/sequence/, sim/imu/, eval/, tools/)" \
  "${inc}(render|scenes|trajectories|sim/sequence|sim/imu|eval|tools)/" vio
check "eval/ must not include vio/ or tools/ (it scores plain files of any estimator)" \
  "${inc}(vio|tools)/" eval
check "the foundation (sim/camera, sim/imu, sim/io) must not include the modules above it" \
  "${inc}(render|scenes|trajectories|vio|sim/sequence|tools)/" sim/camera sim/imu sim/io sim/rosbag
check "render/ must not include sim/ (it casts the rays it is handed)" "${inc}sim/" render
check "common/ is a leaf: it must not include any palsim module" \
  "${inc}(common|render|scenes|trajectories|vio|sim|tools)/" common
check "trajectories/ must not include render/, scenes/, sim/sequence/, vio/ or tools/" \
  "${inc}(render|scenes|sim/sequence|vio|tools)/" trajectories
# Files outside render/ (and outside build/, .git/):
mapfile -t not_render < <(find . \( -path ./build -o -path ./.git -o -path ./render \) -prune -o -type f \
  \( -name '*.h' -o -name '*.hpp' -o -name '*.cpp' -o -name '*.cc' \) -print)
mapfile -t not_scenes < <(find . \( -path ./build -o -path ./.git -o -path ./scenes \) -prune -o -type f \
  \( -name '*.h' -o -name '*.hpp' -o -name '*.cpp' -o -name '*.cc' \) -print)
if ((${#not_render[@]})); then
  hits=$(grep -nE "${inc}(embree[0-9]*/|OpenEXR/|Imath/|Imf[A-Za-z]*\.h)" "${not_render[@]}" 2>/dev/null)
  [ -n "$hits" ] && { echo "layering violation: only render/ may include Embree or OpenEXR"; echo "$hits" | sed 's/^/  /'; fail=1; }
fi
if ((${#not_scenes[@]})); then
  hits=$(grep -nE "${inc}tiny_gltf" "${not_scenes[@]}" 2>/dev/null)
  [ -n "$hits" ] && { echo "layering violation: only scenes/ may include tinygltf"; echo "$hits" | sed 's/^/  /'; fail=1; }
fi
# OpenGV only in vio/ (and its tests).
mapfile -t not_vio < <(find . \( -path ./build -o -path ./.git -o -path ./vio -o -path ./tests \) -prune -o -type f \
  \( -name '*.h' -o -name '*.hpp' -o -name '*.cpp' -o -name '*.cc' \) -print)
if ((${#not_vio[@]})); then
  hits=$(grep -nE "${inc}opengv/" "${not_vio[@]}" 2>/dev/null)
  [ -n "$hits" ] && { echo "layering violation: only vio/ may include OpenGV"; echo "$hits" | sed 's/^/  /'; fail=1; }
fi
# ROS1 headers only in sim/rosbag/ (and the tests that read bags back).
mapfile -t not_rosbag < <(find . \( -path ./build -o -path ./.git -o -path ./sim/rosbag -o -path ./tests \) -prune -o -type f \
  \( -name '*.h' -o -name '*.hpp' -o -name '*.cpp' -o -name '*.cc' \) -print)
if ((${#not_rosbag[@]})); then
  hits=$(grep -nE "${inc}(rosbag|sensor_msgs|geometry_msgs|std_msgs|ros)/" "${not_rosbag[@]}" 2>/dev/null)
  [ -n "$hits" ] && { echo "layering violation: only sim/rosbag/ may include ROS headers"; echo "$hits" | sed 's/^/  /'; fail=1; }
fi
if [ $fail -eq 0 ]; then echo "layering: ok"; fi
exit $fail
