#!/usr/bin/env bash
# Regenerates the reference scenes in scenes/reference/ with the built r2s2 tool (${R2S2_BUILD_DIR:-build}).
# The test ProceduralScene.ShippedReferenceScenesAreReproducible fails when they are stale.
set -euo pipefail
cd "$(dirname "$0")/.."
r2s2=${R2S2_BUILD_DIR:-build}/tools/r2s2
for spec in "urban 2" "urban 16" "highway 3" "highway 4"; do
  set -- $spec
  "$r2s2" scene --kind "$1" --seed "$2" --duration 4 --out "scenes/reference/$1-$2.glb"
done
