#!/usr/bin/env bash
# Validates generated scenes with the Khronos glTF-Validator (tools/gltf-validate). Fails on any error;
# exits 77 (ctest: skipped) only when node is not installed.
set -euo pipefail
r2s2=$1
src=$2
out=$3
if ! command -v node >/dev/null 2>&1; then
  echo "SKIPPED: node (Node.js) is not installed; run scripts/install-deps.sh to validate scenes"
  exit 77
fi
tool="$src/tools/gltf-validate"
if [ ! -d "$tool/node_modules/gltf-validator" ]; then
  echo "error: gltf-validator is not installed in $tool/node_modules; run scripts/install-node-tools.sh" >&2
  exit 1
fi
mkdir -p "$out"
files=()
for kind in urban highway; do
  for seed in 1 2 3; do
    "$r2s2" scene --kind "$kind" --seed "$seed" --duration 6 --out "$out/$kind-$seed.glb" >/dev/null
    files+=("$out/$kind-$seed.glb")
  done
done
"$r2s2" scene --kind urban --seed 4 --ego-speed 0 --duration 3 --out "$out/urban-stationary.gltf" >/dev/null
"$r2s2" scene --kind highway --seed 4 --duration 3 --embed --out "$out/highway-embedded.gltf" >/dev/null
files+=("$out/urban-stationary.gltf" "$out/highway-embedded.gltf")
# Shipped reference scenes too, when present.
for f in "$src"/scenes/reference/*.glb; do
  [ -e "$f" ] && files+=("$f")
done
node "$tool/validate.js" --max-warnings 0 "${files[@]}"
