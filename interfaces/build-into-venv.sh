#!/usr/bin/env bash
# Builds interfaces/ul_inverse_interfaces into a venv that has ROS 2 Jazzy's wheels
# (rclpy, common interfaces), so that `from ul_inverse_interfaces.action import
# FollowOutputs` works there with no environment variables (the wheels' start-up hook puts
# VENV/lib on LD_LIBRARY_PATH). On a ROS 2 install use colcon instead (README).
#
#   bash interfaces/build-into-venv.sh VENV
#
# Needs cmake (the system's, or the PyPI wheel: USE_PIP_CMAKE=1), gcc, g++ and the
# headers of the venv's Python (CPython 3.11, as the wheels).
set -euo pipefail
HERE=$(cd "$(dirname "$0")" && pwd)
V=$(cd "${1:?usage: build-into-venv.sh VENV}" && pwd)
PKG=$HERE/ul_inverse_interfaces
BUILD=$V/.ul_inverse_interfaces-build
stamp=$V/.ul_inverse_interfaces-installed
newest=$(find "$PKG" "$HERE/requirements-build.txt" "$0" -type f -newer "$stamp" 2>/dev/null | head -1 || true)
if [ -f "$stamp" ] && [ -z "$newest" ]; then
  exit 0
fi
echo "setup: building ul_inverse_interfaces into $V (about 80 s the first time)" >&2
# build-time pieces whose wheels exist but that the wheels' metadata does not pull in
"$V/bin/python" -m pip install -q --disable-pip-version-check -r "$HERE/requirements-build.txt"
if [ "${USE_PIP_CMAKE:-0}" = 1 ] || ! command -v cmake >/dev/null; then
  "$V/bin/python" -m pip install -q --disable-pip-version-check cmake==4.5.1 ninja==1.13.2
  CMAKE=$V/bin/cmake
else
  CMAKE=$(command -v cmake)
fi
if [ -x "$V/bin/ninja" ] || command -v ninja >/dev/null; then GEN=Ninja; else GEN="Unix Makefiles"; fi
export PATH=$V/bin:$PATH
# The wheels were built in a manylinux container: their exported *_rosidl_generator_py
# CMake targets name /opt/python/cp311-cp311/... include folders, which CMake rejects as
# missing. Point them at this interpreter's headers and numpy.
PYINC=$("$V/bin/python" -c 'import sysconfig; print(sysconfig.get_paths()["include"])')
NPINC=$("$V/bin/python" -c 'import numpy; print(numpy.get_include())')
if [ ! -f "$PYINC/Python.h" ]; then
  echo "setup: no $PYINC/Python.h: install the Python 3.11 development headers" >&2
  exit 1
fi
{ grep -rlZ --include='*.cmake' /opt/python/cp311-cp311 "$V/share" || true; } | xargs -0 -r sed -i \
  -e "s#/opt/python/cp311-cp311/include/python3.11#$PYINC#g" \
  -e "s#/opt/python/cp311-cp311/lib/python3.11/site-packages/numpy/_core/include#$NPINC#g"
# the ament index is read at configure time (type support discovery)
export AMENT_PREFIX_PATH=$V CMAKE_PREFIX_PATH=$V
mkdir -p "$BUILD"
log=$BUILD/log.txt
if ! { "$CMAKE" -S "$PKG" -B "$BUILD" -G "$GEN" -DCMAKE_BUILD_TYPE=Release -DBUILD_TESTING=OFF \
         -DCMAKE_INSTALL_PREFIX="$V" -DPython3_EXECUTABLE="$V/bin/python" &&
       "$CMAKE" --build "$BUILD" -j"${JOBS:-2}" &&
       "$CMAKE" --install "$BUILD"; } >"$log" 2>&1; then
  tail -30 "$log" >&2
  echo "setup: building ul_inverse_interfaces failed (whole log: $log)" >&2
  exit 1
fi
"$V/bin/python" -c 'from rclpy.type_support import check_for_type_support
from ul_inverse_interfaces.action import FollowOutputs
check_for_type_support(FollowOutputs)' || { echo "setup: ul_inverse_interfaces built but does not load" >&2; exit 1; }
touch "$stamp"
