#!/usr/bin/env bash
# Installs what resos needs to build and test, from Debian 12 packages only (run as root).
set -euo pipefail
packages=(
  g++ cmake ninja-build pkg-config
  libeigen3-dev libtbb-dev libhdf5-dev libcli11-dev libtomlplusplus-dev nlohmann-json3-dev
  doctest-dev hdf5-tools python3-h5py python3-numpy
  libopenmpi-dev openmpi-bin
)
# The diagrams (resos plot, resos optimise --plot: the scripts of plot/) and their ctests:
# matplotlib for /usr/bin/python3.
packages+=(python3-matplotlib)
# The fuzz targets (cmake -DRESOS_FUZZ=ON, scripts/test.sh): clang-14 with libFuzzer and the
# sanitizer runtimes.
if [ "${RESOS_SKIP_FUZZ:-0}" != 1 ]; then
  packages+=(clang-14 libclang-rt-14-dev libfuzzer-14-dev)
fi
# The tests that read snapshots with the tools users have (MDAnalysis, ParaView under xvfb-run):
# scripts/test.sh sets RESOS_TEST_TOOLS=1; the default build and scripts/quickstart.sh do not need
# them (tests/python/CMakeLists.txt skips what is missing).
if [ "${RESOS_TEST_TOOLS:-0}" = 1 ]; then
  packages+=(python3-mdanalysis python3-paraview paraview xvfb xauth)
fi
# Opt-in: the GPU build (cmake -DRESOS_OFFLOAD=ON, docs/gpu.md). The default build never needs it.
if [ "${RESOS_OFFLOAD:-0}" = 1 ]; then
  packages+=(gcc-12-offload-nvptx libgomp-plugin-nvptx1)
fi
missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -eq 0 ]; then
  echo "install-deps: all packages present"
  exit 0
fi
echo "install-deps: installing ${missing[*]}"
if [ "$(id -u)" -ne 0 ]; then SUDO=sudo; else SUDO=; fi
$SUDO apt-get update -qq
DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
