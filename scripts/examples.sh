#!/usr/bin/env bash
# Set everything up, then run graspkit's main job (the force-closure test) on every shipped example.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh yaml
for f in examples/*.yaml; do
  echo "== $f"
  .venv/bin/graspkit closure "$f"
done
