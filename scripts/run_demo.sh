#!/usr/bin/env bash
# emtc's main job on the bundled data: fit the calibration table, then report the validation
# table's errors before and after correction.
set -euo pipefail
HERE=$(cd "$(dirname "$0")" && pwd)
"$HERE/install_deps.sh"
source "$HERE/env.sh"
emtc_build_plain >/dev/null
BIN=$EMTC_BUILD/plain
DATA=$EMTC_ROOT/data
OUT=$EMTC_BUILD/demo
mkdir -p "$OUT"
"$BIN/emtc_fit" "$DATA/cave_calibration.csv" -o "$OUT/calibration.yaml" --order 3 --length-unit ft
echo
"$BIN/emtc_eval" "$OUT/calibration.yaml" "$DATA/cave_validation.csv" --residuals "$OUT/residuals.csv"
