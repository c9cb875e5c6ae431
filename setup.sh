#!/usr/bin/env bash
# Creates .venv with the pinned dependencies of requirements.txt and installs ul_inverse
# into it, then builds the interface package interfaces/ul_inverse_interfaces (the
# FollowOutputs action) into the same venv with CMake and the ROS 2 wheels' generators
# (requirements-interfaces.txt; about 80 s the first time). Re-running is cheap: each part
# is redone only when its inputs changed. UL_INVERSE_NO_INTERFACES=1 skips the interfaces
# (the nodes then run without the action).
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
# byte-compile the package (an editable install is not; where PYTHONDONTWRITEBYTECODE is set,
# as on this machine, each node process would compile it again: ~0.3 s of CPU per start)
.venv/bin/python -m compileall -q -j 0 ul_inverse test > /dev/null
[ "${UL_INVERSE_NO_INTERFACES:-0}" = 1 ] && exit 0
exec bash interfaces/build-into-venv.sh "$PWD/.venv"
