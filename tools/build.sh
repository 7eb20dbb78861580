#!/usr/bin/env bash
# Configures and builds palsim into build/ (Release, Ninja). Used by test.sh and demo.sh.
# In CI (CI=true) warnings are errors.
set -euo pipefail
cd "$(dirname "$0")/.."
werror=OFF
[ "${CI:-}" = "true" ] && werror=ON
cmake -S . -B build -G Ninja -DCMAKE_BUILD_TYPE=Release -DPALSIM_WERROR="${PALSIM_WERROR:-$werror}" >/dev/null
jobs=$(nproc 2>/dev/null || echo 2)
cmake --build build -j "$jobs"
