#!/usr/bin/env bash
# For each reference scene in scenes/reference/: the simulator's camera render and a bird's-eye radar image and
# range-Doppler map of one simulated frame (paper-16ch, t = 1 s), into scenes/reference/images/.
# Needs the simulator (r2s2 sim), r2s2 process and python3 with numpy.
set -euo pipefail
cd "$(dirname "$0")/.."
r2s2=${R2S2_BUILD_DIR:-build}/tools/r2s2
radar=configs/radars/paper-16ch.json
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
echo '{"output": {"camera": true, "camera_width": 960, "camera_height": 540}}' > "$tmp/options.json"
mkdir -p scenes/reference/images
for scene in scenes/reference/*.glb; do
  name=$(basename "$scene" .glb)
  "$r2s2" sim --scene "$scene" --radar "$radar" --out "$tmp/$name" --frames 1 --start-time 1.0 --seed 1 \
    --options "$tmp/options.json" --quiet > /dev/null
  "$r2s2" process --radar "$radar" --in "$tmp/$name/frames/000000.adc.npy" --out "$tmp/$name/proc" > /dev/null
  cp "$tmp/$name/proc/bev.png" "scenes/reference/images/$name-bev.png"
  cp "$tmp/$name/proc/rd.png" "scenes/reference/images/$name-rd.png"
  python3 scripts/npy_rgb_to_png.py "$tmp/$name/frames/000000.camera_rgb.npy" "scenes/reference/images/$name-camera.png"
  echo "scenes/reference/images/$name-{camera,bev,rd}.png"
done
