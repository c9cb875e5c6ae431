#!/usr/bin/env bash
# Creates .venv with the pinned dependencies of requirements.txt and installs ul_inverse
# into it. Re-running is cheap: it only reinstalls when requirements.txt or setup.py changed.
set -euo pipefail
cd "$(dirname "$0")"
PY=${PYTHON:-$(command -v python3.11 || command -v python3)}
stamp=.venv/.ul_inverse-installed
if [ ! -x .venv/bin/python ] || [ requirements.txt -nt "$stamp" ] || [ setup.py -nt "$stamp" ] || [ setup.cfg -nt "$stamp" ]; then
  echo "setup: creating .venv with $($PY --version) (about a minute the first time)" >&2
  "$PY" -m venv .venv
  .venv/bin/python -m pip install -q --disable-pip-version-check -r requirements.txt
  .venv/bin/python -m pip install -q --disable-pip-version-check --no-deps --no-build-isolation -e .
  touch "$stamp"
fi
