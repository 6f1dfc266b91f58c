#!/usr/bin/env bash
# Command (1) of the README: set up, build, and run the demo on the built-in default scan.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
cmake -S . -B build -DCMAKE_BUILD_TYPE=Release -DSEAMSTREAM_TESTS=OFF >/dev/null
cmake --build build -j"$(nproc)" --target seamstream
build/bin/seamstream demo "$@"
