// The USB packet dump (drivers/usbmon_io): written as pcapng, read back through libpcap (another
// implementation of the format), the usbmon header's fields where the kernel's usbmon.rst puts them;
// a frame claiming more data than it carries is counted, never read past.
#include "seamstream/drivers/usbmon_io.hpp"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <iterator>
#include <vector>

namespace dr = seamstream::drivers;

namespace {
struct Seen {
  std::vector<dr::UsbmonEvent> ev;
  std::vector<std::vector<std::uint8_t>> data;
  static void on(void* c, const dr::UsbmonEvent& e) {
    auto* s = static_cast<Seen*>(c);
    s->ev.push_back(e);
    s->data.emplace_back(e.data, e.data + e.len);
  }
};
}  // namespace

TEST(Usbmon, ADumpReadsBackThroughLibpcapWithItsFields) {
  const std::string p = (std::filesystem::temp_directory_path() / "seamstream_usbmon.pcapng").string();
  std::string err;
  auto w = dr::UsbmonWriter::create(p, &err);
  ASSERT_TRUE(w) << err;
  std::vector<std::uint8_t> a(1001), b(16);
  for (std::size_t i = 0; i < a.size(); ++i) a[i] = static_cast<std::uint8_t>(i);
  dr::UsbmonEvent e;
  e.ts_ns = 1765000000123456000ull;
  e.urb_id = 7;
  e.device = 2;
  e.bus = 1;
  e.data = a.data();
  e.len = a.size();
  ASSERT_TRUE(w->write(e));
  e.data = b.data();
  e.len = b.size();
  e.xfer_type = 2;  // a control transfer: not the stream
  ASSERT_TRUE(w->write(e));
  ASSERT_TRUE(w->close(&err)) << err;
  // The file's bytes: section header (28), interface (20, link type 220 at +8), then the first packet
  // block, whose usbmon header starts at 48 + 28: type 'C' at +8, transfer type 3 at +9, endpoint 0x81.
  std::ifstream f(p, std::ios::binary);
  const std::vector<std::uint8_t> bytes((std::istreambuf_iterator<char>(f)), {});
  ASSERT_GT(bytes.size(), 120u);
  EXPECT_EQ(bytes[28 + 8], 220);
  EXPECT_EQ(bytes[0], 0x0A);
  EXPECT_EQ(bytes[76 + 8], 'C');
  EXPECT_EQ(bytes[76 + 9], 3);
  EXPECT_EQ(bytes[76 + 10], 0x81);
  Seen s;
  dr::UsbmonReadStats st;
  ASSERT_TRUE(dr::read_usbmon(p, &Seen::on, &s, &st, &err)) << err;
  EXPECT_EQ(st.frames, 2u);
  EXPECT_EQ(st.bulk_in, 1u);
  EXPECT_EQ(st.other, 1u);
  ASSERT_EQ(s.ev.size(), 1u);
  EXPECT_EQ(s.data[0], a);
  EXPECT_EQ(s.ev[0].urb_id, 7u);
  EXPECT_EQ(s.ev[0].bus, 1);
  EXPECT_EQ(s.ev[0].ts_ns, 1765000000123456000ull);  // microseconds kept
  // A header claiming 100,000 bytes of a 1,001-byte frame: counted, and only the frame's bytes given.
  std::vector<std::uint8_t> bad = bytes;
  bad[76 + 36] = 0xA0, bad[76 + 37] = 0x86, bad[76 + 38] = 0x01, bad[76 + 39] = 0;
  std::ofstream(p, std::ios::binary).write(reinterpret_cast<const char*>(bad.data()), static_cast<std::streamsize>(bad.size()));
  Seen t;
  dr::UsbmonReadStats st2;
  ASSERT_TRUE(dr::read_usbmon(p, &Seen::on, &t, &st2, &err)) << err;
  EXPECT_EQ(st2.claimed_more, 1u);
  ASSERT_EQ(t.data.size(), 1u);
  EXPECT_EQ(t.data[0], a);
  std::ofstream(p, std::ios::binary) << "not a capture";
  EXPECT_FALSE(dr::read_usbmon(p, &Seen::on, &t, &st2, &err));
}
