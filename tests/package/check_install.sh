#!/usr/bin/env bash
# Installs the build into a temporary prefix, then builds and runs a consumer project against it:
# C++ and C through find_package(seamstream CONFIG), and C through pkg-config.
set -euo pipefail
build=${1:?build dir}; src=${2:?source dir}
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
cmake --install "$build" --prefix "$tmp/prefix" >/dev/null
cmake -S "$src/tests/package/consumer" -B "$tmp/consumer" -DCMAKE_PREFIX_PATH="$tmp/prefix" >/dev/null
cmake --build "$tmp/consumer" >/dev/null
"$tmp/consumer/consumer_cpp"
"$tmp/consumer/consumer_c"
export PKG_CONFIG_PATH="$tmp/prefix/lib/pkgconfig"
cc -std=c99 "$src/tests/package/consumer/main.c" -o "$tmp/pc_c" $(pkg-config --cflags seamstream) $(pkg-config --libs --static seamstream)
"$tmp/pc_c"
echo "package: find_package and pkg-config consumers built and ran"
