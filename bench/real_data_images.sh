#!/usr/bin/env bash
# Regenerates docs/images/real/: imports the shared AWR1843 road recording (usrr sub-frame) and runs
# `r2s2 process` on a few frames. Usage: bash bench/real_data_images.sh [BUILD_DIR]
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
build=${1:-$root/build}
data=${R2S2_REAL_DATA:-$root/../shared/realdata}
[ -d "$data/awr1843-road/radar" ] || { echo "real data not found at $data (set R2S2_REAL_DATA)"; exit 1; }
work=$(mktemp -d); trap 'rm -rf "$work"' EXIT
"$build/tools/r2s2" import --capture "$root/configs/captures/awr1843-road.json" --input "$data/awr1843-road/radar" --out "$work/road"
for f in 000005 000025 000045; do
  "$build/tools/r2s2" process --radar "$root/configs/radars/awr1843-usrr.json" --in "$work/road/frames/$f.adc.npy" \
    --out "$work/proc/$f" --remove-dc
  for img in rd bev; do cp "$work/proc/$f/$img.png" "$root/docs/images/real/road-$f-$img.png"; done
done
echo "wrote $root/docs/images/real/"
