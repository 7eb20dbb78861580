#!/usr/bin/env bash
# Installs the Debian 12 packages palsim needs to build and test. Idempotent: when everything is
# present it only asks dpkg and returns within a second. Needs root (or sudo) to install.
set -euo pipefail

PACKAGES=(
  # toolchain
  cmake g++ ninja-build pkg-config
  # libraries of the whole project
  libeigen3-dev          # linear algebra everywhere
  libopencv-dev          # image I/O, KLT front end, cv::fisheye / cv::projectPoints references
  libopencv-contrib-dev  # cv::omnidir (ccalib), reference for the MEI model in tests
  libceres-dev           # VIO back end
  libopengv-dev          # bearing-vector relative/absolute pose, RANSAC, triangulation (vio/ only)
  libembree-dev          # ray casting (render/ only)
  libopenexr-dev         # float range maps (render/ only)
  libtinygltf-dev        # glTF scenes (scenes/ only)
  nlohmann-json3-dev     # JSON output of the CLI (and tinygltf's JSON parser)
  libyaml-cpp-dev        # Kalibr yaml and palsim configs (flow sequences)
  libcli11-dev           # command line
  libgtest-dev libgmock-dev  # tests
  libbenchmark-dev       # benchmarks
  python3-matplotlib     # every report picture (tools/plots/palsim_plots.py; brings python3-numpy)
  # ROS1 bags of a sequence (sim/sequence/rosbag_io.cpp only): the bag library and message headers
  librosbag-storage-dev libsensor-msgs-dev libgeometry-msgs-dev
  # experiments: jobs run through GNU parallel (tested; tools/cluster/ has the Slurm variant)
  parallel
)

missing=()
for p in "${PACKAGES[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q 'install ok installed'; then
    missing+=("$p")
  fi
done

if ((${#missing[@]} == 0)); then
  echo "setup: all ${#PACKAGES[@]} packages present"
  exit 0
fi

echo "setup: installing ${missing[*]}"
SUDO=()
if [ "$(id -u)" -ne 0 ]; then
  if command -v sudo >/dev/null 2>&1; then SUDO=(sudo); else
    echo "setup: need root (or sudo) to install: ${missing[*]}" >&2; exit 1
  fi
fi
export DEBIAN_FRONTEND=noninteractive
"${SUDO[@]}" apt-get update -qq
"${SUDO[@]}" apt-get install -y -qq --no-install-recommends "${missing[@]}"
echo "setup: done"
