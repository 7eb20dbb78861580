#!/usr/bin/env bash
# Configures and builds palsim into build/ (Release, Ninja). Used by test.sh and demo.sh.
# Warnings are errors here (as in CI), so a local run sees what CI sees and demo.sh and test.sh
# share one configuration; PALSIM_WERROR=OFF tools/build.sh relaxes it.
set -euo pipefail
cd "$(dirname "$0")/.."
cmake -S . -B build -G Ninja -DCMAKE_BUILD_TYPE=Release -DPALSIM_WERROR="${PALSIM_WERROR:-ON}" >/dev/null
jobs=$(nproc 2>/dev/null || echo 2)
cmake --build build -j "$jobs"
