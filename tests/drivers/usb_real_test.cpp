// A real USB profiler, where one is attached (VID:PID 1209:5353, or SEAMSTREAM_USB_DEVICE=VID:PID):
// it must describe itself and stream records. Skips with the reason where there is no USB or no
// such device; a device found that then fails (to list, open or stream) fails the test; the emulated device's
// tests (tests/usb/) cover the code.
#include <gtest/gtest.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>

#include "seamstream/drivers/usb_source.hpp"

namespace dr = seamstream::drivers;

TEST(Usb, ARealDeviceStreams) {
  unsigned vid = 0x1209, pid = 0x5353;
  if (const char* d = std::getenv("SEAMSTREAM_USB_DEVICE")) std::sscanf(d, "%x:%x", &vid, &pid);
  // Skips only where the machine has no USB at all; where it has, a failure to list is a failure.
  if (!std::filesystem::exists("/dev/bus/usb") && !std::filesystem::exists("/sys/bus/usb/devices"))
    GTEST_SKIP() << "no USB on this machine (no /dev/bus/usb, no /sys/bus/usb): the emulated device's tests cover the code";
  std::string err;
  const auto list = dr::usb_list(static_cast<std::uint16_t>(vid), static_cast<std::uint16_t>(pid), &err);
  ASSERT_TRUE(err.empty()) << "this machine has USB, but listing its devices failed: " << err;
  if (list.empty()) GTEST_SKIP() << "no USB profiler " << std::hex << vid << ":" << pid << " attached";
  dr::UsbSourceConfig c;
  c.vid = static_cast<std::uint16_t>(vid);
  c.pid = static_cast<std::uint16_t>(pid);
  auto src = dr::UsbSource::open(c, &err);
  ASSERT_TRUE(src) << err;
  EXPECT_GT(src->info().points_per_profile, 0);
  std::uint64_t records = 0;
  for (int i = 0; i < 200 && records == 0; ++i)
    ASSERT_GE(src->poll(10, [](void* n, const seamstream::proto::usb::RecordHeader&, const std::uint8_t*, std::size_t) {
      ++*static_cast<std::uint64_t*>(n);
    }, &records, &err), 0) << err;
  EXPECT_GT(records, 0u) << "the device streamed nothing in 2 s";
}
