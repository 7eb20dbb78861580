#!/usr/bin/env bash
# Set-up, build, and every test (ctest). This is what CI runs.
set -euo pipefail
cd "$(dirname "$0")/.."
tools/setup.sh
start=$(date +%s)
tools/build.sh
echo "test.sh: build took $(( $(date +%s) - start )) s"
jobs=$(nproc 2>/dev/null || echo 2)
ctest --test-dir build --output-on-failure -j "$jobs"
