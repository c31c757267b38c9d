#!/usr/bin/env bash
# Installs the project's Node.js tools (the Khronos glTF-Validator in tools/gltf-validate) from the npm
# registry into tools/gltf-validate/node_modules. Idempotent: an up-to-date install is left alone.
set -euo pipefail
cd "$(dirname "$0")/../tools/gltf-validate"
if ! command -v npm >/dev/null 2>&1; then
  echo "install-node-tools: npm not found (scripts/install-deps.sh installs nodejs and npm)" >&2
  exit 1
fi
if [ -f node_modules/gltf-validator/package.json ] && node -e "require('gltf-validator')" >/dev/null 2>&1; then
  echo "install-node-tools: gltf-validator present"
  exit 0
fi
npm ci --no-audit --no-fund --loglevel=error
echo "install-node-tools: installed gltf-validator"
