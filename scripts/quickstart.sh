#!/usr/bin/env bash
# One command for a new user: install what is missing, build (Release, native), and run the
# main job on a built-in example mixture.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install-deps.sh
cmake -S . -B build -G Ninja -DCMAKE_BUILD_TYPE=Release -DRESOS_BUILD_TESTS=OFF
cmake --build build --target resos
# The original study's setup (6 fractions, active share 0.51) at a smaller N: ~1 min per repetition.
./build/app/resos estimate examples/fuller3.toml --n 20000 --fractions 6 --active-share 0.51 --repeat 2 --json build/example-estimate.json
