#!/usr/bin/env bash
# The robot correction (firmware_iface/include/seamstream/seamstream_robot.h) on the Cortex-M7:
# runs the QEMU image (mps2-an500, -icount shift=0: SysTick counts instructions) and compares its
# result line with the host's run of the same workload (tests/robot/robot_c_test.c); prints the cost
# in instructions a cycle.
#   scripts/check_m7_robot_qemu.sh build-m7/bin/seamstream_m7_robot_qemu.elf build/bin/seamstream_robot_c_test
set -euo pipefail
elf=${1:?seamstream_m7_robot_qemu.elf}
host_bin=${2:?seamstream_robot_c_test}
# shellcheck source=scripts/m7_qemu.sh
. "$(dirname "$0")/m7_qemu.sh"
out=$(mktemp)
trap 'rm -f "$out"' EXIT
m7_qemu_run check_m7_robot_qemu "$elf" "$out"
m7=$(grep '^seamstream-m7-robot: ' "$out" || true)
cost=$(grep '^seamstream-m7-robot-cost: ' "$out" || true)
host=$("$host_bin" | grep '^seamstream-m7-robot: ' || true)
echo "Cortex-M7 (QEMU mps2-an500): ${m7#seamstream-m7-robot: }"
echo "host build:                  ${host#seamstream-m7-robot: }"
echo "Cortex-M7 cost: ${cost#seamstream-m7-robot-cost: }"
if [ -z "$m7" ] || [ "$m7" != "$host" ]; then
  echo "check_m7_robot_qemu: the Cortex-M7 image and the host build disagree" >&2
  exit 1
fi
echo "check_m7_robot_qemu: identical"
