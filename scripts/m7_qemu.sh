# Sourced by scripts/check_m7_qemu.sh and scripts/check_m7_robot_qemu.sh: runs a Cortex-M7 image
# under QEMU (machine mps2-an500, a Cortex-M7 board) with its semihosting console in a file.
# QEMU runs with -icount shift=0 (one nanosecond of virtual time an instruction), so the image's
# SysTick counts instructions (firmware_iface/cortex_m7/qemu_io.h).
#   m7_qemu_run NAME ELF OUT   (NAME: the calling script's, for its messages)

m7_qemu_run() {
  local name=$1 elf=$2 out=$3
  if ! command -v qemu-system-arm >/dev/null; then
    echo "$name: qemu-system-arm is missing (scripts/setup.sh --cross installs it)" >&2
    exit 1
  fi
  # The semihosting console goes to a file chardev (with -nographic it would share QEMU's stdio).
  timeout 300 qemu-system-arm -M mps2-an500 -icount shift=0 -display none -monitor none -serial none \
    -chardev file,id=sh,path="$out" -semihosting-config enable=on,target=native,chardev=sh -kernel "$elf"
}
