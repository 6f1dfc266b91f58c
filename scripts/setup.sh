#!/usr/bin/env bash
# Installs every Debian package the build, the two commands (scripts/demo.sh, scripts/test.sh) and
# scripts/figures.sh need; the test Setup.InstallsEveryProgramTheCommandsRun checks that every program
# they run comes from one of these (or from Debian's essential set). Idempotent: installs only what is
# missing, and runs apt-get update only then. Run as root (or with sudo available).
set -euo pipefail

packages=(
  cmake g++ make pkg-config
  python3                # stack_usage.py, the tests' independent decoders, tests/tools/check_setup_covers_tools.py
  libeigen3-dev          # fixed-size matrices in the core
  liblzf-dev             # PCL's binary_compressed PCD
  libgtest-dev           # tests
  libbenchmark-dev       # benchmarks
  libpcap-dev            # capture files
  libsodium-dev          # robot-link authentication
  nlohmann-json3-dev     # the CLI's JSON
  libcli11-dev           # the CLI's options
  libpng-dev             # the CLI's pictures
  libnanoflann-dev       # k-d tree of the whole-cloud filters (host/filters)
  libusb-1.0-0-dev       # USB profilers (drivers/usb_source)
  libpugixml-dev         # KUKA RSI's XML (drivers/robot, the robot simulators)
  libprotobuf-dev        # ABB EGM's messages (drivers/robot, the robot simulators)
  protobuf-compiler      # egm.proto to C++ (drivers/robot, the robot simulators)
  libumockdev-dev umockdev  # the emulated USB device the USB tests run libusb against
  libaravis-dev aravis-tools  # GigE Vision / USB3 Vision cameras (drivers/genicam) and the fake camera the tests run
  tshark                 # the Wireshark dissector test
  draco                  # bytes-per-point comparison (draco_encoder)
  clang libclang-rt-14-dev  # the sanitizer build (ASan + UBSan) and the libFuzzer targets
  clang-tidy             # the test command's static analysis (.clang-tidy)
  cppcheck               # the test command's static analysis
  valgrind               # figures.sh callgrind: instructions a point
)

# --cross: also the cross compilers and qemu-user for the ARM targets (toolchains/), and
# qemu-system-arm for the Cortex-M7 image (machine mps2-an500).
# --pcl: also PCL 1.13, the oracle of the filter and ICP tests and the peer benchmarks' rival (about
# 800 packages, 80 s on the 2-core VM; never a dependency of lib/ or firmware_iface/).
for a in "$@"; do
  case $a in
    --cross) packages+=(g++-aarch64-linux-gnu g++-arm-linux-gnueabihf qemu-user gcc-arm-none-eabi libnewlib-arm-none-eabi
                        libstdc++-arm-none-eabi-newlib qemu-system-arm) ;;
    --pcl) packages+=(libpcl-dev) ;;
    *) echo "setup: unknown option $a (--cross, --pcl)" >&2; exit 2 ;;
  esac
done

missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done

if [ ${#missing[@]} -eq 0 ]; then
  echo "setup: all ${#packages[@]} packages present"
  exit 0
fi

SUDO=""
[ "$(id -u)" -eq 0 ] || SUDO="sudo"
echo "setup: installing ${missing[*]}"
$SUDO apt-get update -qq
DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
echo "setup: done"
