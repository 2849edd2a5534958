#!/usr/bin/env bash
# Create .venv (if missing) and install graspkit into it with the extras named in $1 (default: yaml).
set -euo pipefail
cd "$(dirname "$0")/.."
extras="${1:-yaml}"
if [ ! -x .venv/bin/python ]; then
  python3 -m venv .venv
fi
.venv/bin/python -m pip install --quiet --disable-pip-version-check -e ".[${extras}]"
