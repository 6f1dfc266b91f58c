#!/usr/bin/env bash
# Runs the Cortex-M7 image under QEMU (machine mps2-an500, a Cortex-M7 board; semihosting for its
# output and exit code) and checks its results against the host build of the same work on the same
# embedded scan: points in, kept, represented, rejected, frames and their bytes, and CRC-32Cs of
# every reduced point and every frame must be identical. QEMU runs with -icount shift=0 (one
# nanosecond of virtual time an instruction), so the image's SysTick counts instructions: its second
# line is what a profile costs on the Cortex-M7, in instructions (QEMU counts no cycles).
#   scripts/check_m7_qemu.sh build-m7/bin/seamstream_m7_qemu.elf build/bin/seamstream_m7_reference
set -euo pipefail
elf=${1:?seamstream_m7_qemu.elf}
ref=${2:?seamstream_m7_reference}
# shellcheck source=scripts/m7_qemu.sh
. "$(dirname "$0")/m7_qemu.sh"
out=$(mktemp)
trap 'rm -f "$out"' EXIT
m7_qemu_run check_m7_qemu "$elf" "$out"
m7=$(grep '^seamstream-m7: ' "$out" || true)
cost=$(grep '^seamstream-m7-cost: ' "$out" || true)
host=$("$ref")
echo "Cortex-M7 (QEMU mps2-an500): $m7"
echo "host build:                  $host"
echo "Cortex-M7 cost (instructions a ${SCAN_POINTS:-400}-point profile): ${cost#seamstream-m7-cost: }"
if [ -z "$m7" ] || [ "$m7" != "$host" ]; then
  echo "check_m7_qemu: the Cortex-M7 image and the host build disagree" >&2
  exit 1
fi
echo "check_m7_qemu: identical"
