#!/usr/bin/env bash
# Writes tests/data/bunny_npm.ply from the npm package `bunny` 1.0.1 (Mikola Lysenko; the Stanford
# bunny, "License: Public Domain" in its package.json): its 1,839 mesh vertices as an ASCII PLY,
# unchanged (the package's unit). Needs npm and node; the file is committed, so the tests and
# benches never need the network.
set -euo pipefail
cd "$(dirname "$0")/.."
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
(cd "$tmp" && npm pack bunny@1.0.1 --silent >/dev/null && tar xzf bunny-1.0.1.tgz)
node -e '
const b = require(process.argv[1]);
const lines = ["ply", "format ascii 1.0", "comment the npm package bunny 1.0.1 (Stanford bunny, public domain): mesh vertices",
               "element vertex " + b.positions.length, "property float x", "property float y", "property float z", "end_header"];
for (const p of b.positions) lines.push(p.join(" "));
process.stdout.write(lines.join("\n") + "\n");
' "$tmp/package" > tests/data/bunny_npm.ply
echo "wrote tests/data/bunny_npm.ply ($(($(wc -l < tests/data/bunny_npm.ply) - 8)) points)"
