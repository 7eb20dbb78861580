#!/usr/bin/env bash
# Table-II-style rows for several estimators on one palsim sequence, all scored by the same code
# (`palsim eval`: posyaw alignment, RPE pooled over 10..50 % of the ground-truth path).
#
#   tools/peers/table_rows.sh SEQ NAME=EST.tum[@camera] [NAME=EST.tum[@camera] ...]
#
# SEQ       a palsim sequence folder (its groundtruth.tum and, for @camera, its td are used)
# NAME      the row's label (e.g. palsim-vio, LF-VIO, LF-VIO-fixed)
# EST.tum   the estimator's trajectory, TUM format (t[s] tx ty tz qx qy qz qw)
# @camera   the estimate is stamped with the image time (LF-VIO, VINS-Mono): shifted by the
#           sequence's td before matching (palsim eval --est-clock camera); without it the stamps
#           are taken as IMU time (what `palsim vio` writes)
#
# Prints a markdown table on stdout; exits non-zero naming the row whose scoring failed. Optional
# tooling, not run in CI: it needs another estimator's output. See tools/peers/README.md for how to
# get LF-VIO's trajectory on a palsim bag.
set -euo pipefail

here="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
palsim="${PALSIM:-$here/build/bin/palsim}"
if [[ $# -lt 2 ]]; then
  sed -n '2,16p' "${BASH_SOURCE[0]}" | sed 's/^# \{0,1\}//' >&2
  exit 2
fi
[[ -x "$palsim" ]] || { echo "table_rows.sh: $palsim not found (build first, or set PALSIM)" >&2; exit 2; }
seq="$1"
shift
[[ -f "$seq/groundtruth.tum" ]] || { echo "table_rows.sh: $seq: no groundtruth.tum (not a palsim sequence folder)" >&2; exit 2; }

names=() ests=() clocks=()
for row in "$@"; do
  name="${row%%=*}"
  spec="${row#*=}"
  if [[ "$name" == "$row" || -z "$name" || -z "$spec" ]]; then
    echo "table_rows.sh: '$row': expected NAME=EST.tum[@camera]" >&2
    exit 2
  fi
  clock=imu
  est="$spec"
  if [[ "$spec" == *@camera ]]; then
    clock=camera
    est="${spec%@camera}"
  fi
  [[ -f "$est" ]] || { echo "table_rows.sh: $name: $est: no such file" >&2; exit 2; }
  names+=("$name") ests+=("$est") clocks+=("$clock")
done

rows=()
for i in "${!names[@]}"; do
  if ! out="$("$palsim" eval "$seq" "${ests[$i]}" --est-clock "${clocks[$i]}" 2>&1)"; then
    echo "table_rows.sh: ${names[$i]}: palsim eval failed:" >&2
    echo "$out" >&2
    exit 1
  fi
  line="$(printf '%s\n' "$out" | tail -n 1)"
  get() { printf '%s\n' "$line" | tr ' ' '\n' | sed -n "s/^$1=//p"; }
  rows+=("$(printf '| %s | %.4f | %.3f | %.4f | %s |' "${names[$i]}" "$(get ATE_m)" "$(get RPEt_pct)" \
    "$(get RPEr_deg_per_m)" "${clocks[$i]}")")
done
echo "| estimator | ATE [m] | RPEt [%] | RPEr [deg/m] | clock |"
echo "|---|---|---|---|---|"
printf '%s\n' "${rows[@]}"
