// The robot interfaces' cycle path allocates nothing: global operator new and malloc are replaced by
// counting versions (tests/alloc_counter.hpp); RSI and EGM datagrams, good and bad (garbage, truncated, unknown fields,
// oversize), go through the codecs and through a running RobotServer over loopback while armed.
// Built without sanitizers (they interpose malloc themselves).
#include <arpa/inet.h>
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cstdlib>
#include <new>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include "egm.pb.h"
#include "seamstream/drivers/robot_codec.hpp"
#include "seamstream/drivers/robot_server.hpp"
#include "../alloc_counter.hpp"

namespace dr = seamstream::drivers;

namespace {

std::string rob(std::uint64_t ipoc, double x) {
  char b[400];
  std::snprintf(b, sizeof b,
                "<Rob Type=\"KUKA\"><RIst X=\"%.4f\" Y=\"1.0000\" Z=\"2.0000\" A=\"0\" B=\"0\" C=\"180\"/>"
                "<RSol X=\"%.4f\" Y=\"1\" Z=\"2\" A=\"0\" B=\"0\" C=\"180\"/><Delay D=\"0\"/><IPOC>%llu</IPOC></Rob>",
                x, x, static_cast<unsigned long long>(ipoc));
  return b;
}

// An EgmRobot with fields seamstream does not declare (joints, motor state, a long string), as the
// real controller's carries.
std::string egm(std::uint32_t seq, double x) {
  abb::egm::EgmRobot r;
  r.mutable_header()->set_seqno(seq);
  r.mutable_header()->set_tm(seq * 48);
  r.mutable_header()->set_mtype(abb::egm::EgmHeader::MSGTYPE_DATA);
  auto* p = r.mutable_feedback()->mutable_cartesian();
  p->mutable_pos()->set_x(x);
  p->mutable_pos()->set_y(0);
  p->mutable_pos()->set_z(400);
  p->mutable_orient()->set_u0(0);
  p->mutable_orient()->set_u1(1);
  p->mutable_orient()->set_u2(0);
  p->mutable_orient()->set_u3(0);
  std::string s = r.SerializeAsString();
  // field 4 (motorState), length-delimited, and field 20 (a string of 600 bytes): unknown here.
  s += std::string("\x22\x02\x08\x01", 4);
  s += "\xA2\x01";
  s += static_cast<char>(0xD8);
  s += static_cast<char>(0x04);  // 600 as a varint
  s += std::string(600, 'u');
  return s;
}

std::vector<std::string> garbage(const std::string& good) {
  std::mt19937 rng(3);
  std::vector<std::string> g;
  for (int i = 0; i < 20; ++i) {
    std::string r(static_cast<std::size_t>(rng() % 1400 + 1), '\0');
    for (char& c : r) c = static_cast<char>(rng());
    g.push_back(r);
  }
  for (std::size_t k = 1; k < good.size(); k += 7) g.push_back(good.substr(0, k));
  g.push_back(std::string(9000, 'x'));
  g.push_back("<Robot><IPOC>1</IPOC></Robot>");
  g.push_back("<Rob><RIst X=\"1\" Y=\"2\" Z=\"3\"/></Rob>");
  return g;
}

// The counter is in effect in this binary (a zero below means nothing allocated, not nothing counted).
TEST(RobotAlloc, CounterCountsInThisBinary) {
  g_allocs = 0;
  g_armed = true;
  void* p = std::malloc(16);
  auto* q = new std::string(64, 'x');  // a heap buffer: past the small-string room
  g_armed = false;
  std::free(p);
  EXPECT_EQ(q->size(), 64u);
  delete q;
  EXPECT_GE(g_allocs.load(), 2) << "the counting replacements are not in effect";
}

TEST(RobotAlloc, RsiCodecNoAllocation) {
  dr::RsiCodec c{dr::RsiConfig{}};
  const std::string good = rob(4096000, 812.3);
  const auto bad = garbage(good);
  std::vector<char> buf(70000);
  char out[512];
  dr::RsiIn in;
  const double corr[3] = {0.1, -0.2, 0.3};
  g_allocs = 0;
  g_armed = true;
  long parsed = 0, refused = 0;
  for (int round = 0; round < 50; ++round) {
    for (const auto& b : bad) {
      std::memcpy(buf.data(), b.data(), b.size());
      refused += c.parse(buf.data(), b.size(), &in) != dr::RobotBad::kNone;
    }
    std::memcpy(buf.data(), good.data(), good.size());
    parsed += c.parse(buf.data(), good.size(), &in) == dr::RobotBad::kNone;
    (void)c.answer(corr, in.ipoc, out, sizeof out);
  }
  g_armed = false;
  EXPECT_EQ(parsed, 50);
  EXPECT_EQ(refused, 50 * static_cast<long>(bad.size()));
  EXPECT_EQ(g_allocs.load(), 0);
}

TEST(RobotAlloc, EgmCodecNoAllocationWithUnknownFieldsAndGarbage) {
  dr::EgmCodec c;
  const std::string good = egm(1, 800);
  const auto bad = garbage(good);
  std::uint8_t out[256];
  dr::EgmIn in;
  // Armed from the codec's first datagram on: its construction warmed everything up.
  g_allocs = 0;
  g_armed = true;
  long parsed = 0;
  for (int round = 0; round < 50; ++round) {
    for (const auto& b : bad) (void)c.parse(reinterpret_cast<const std::uint8_t*>(b.data()), b.size(), &in);
    parsed += c.parse(reinterpret_cast<const std::uint8_t*>(good.data()), good.size(), &in) == dr::RobotBad::kNone;
    (void)c.answer(static_cast<std::uint32_t>(round), 10, 0.1, 0.2, 5, out, sizeof out);
  }
  g_armed = false;
  EXPECT_EQ(parsed, 50);
  EXPECT_EQ(g_allocs.load(), 0);
}

// The whole server over loopback: 300 cycles of RSI with garbage between them, armed.
TEST(RobotAlloc, RsiServerCyclePathNoAllocation) {
  dr::RobotSpec spec;
  std::string err;
  ASSERT_TRUE(dr::parse_robot_spec("rsi://127.0.0.1:0?side=-1", &spec, &err)) << err;
  auto srv = dr::RobotServer::open(spec, &err);
  ASSERT_TRUE(srv) << err;
  srv->start();
  for (int i = 0; i <= 100; ++i) {
    seamstream::seam::SeamVertex v;
    v.side = -1;
    v.joints = 5;
    v.root[0] = static_cast<float>(i);
    v.root[1] = 1.5f;
    v.dir[2] = 1;
    v.tangent[0] = 1;
    srv->push_vertex(v);
  }
  const int fd = ::socket(AF_INET, SOCK_DGRAM, 0);
  sockaddr_in to{};
  to.sin_family = AF_INET;
  to.sin_port = htons(srv->port());
  to.sin_addr.s_addr = htonl(0x7F000001u);
  const auto bad = garbage(rob(1, 0));
  char in[1024];
  std::vector<std::string> dgs;  // made before arming: the test's own strings allocate
  for (int n = 0; n < 320; ++n) dgs.push_back(rob(4096000u + 4u * static_cast<unsigned>(n), 0.2 * n));
  const auto cycle = [&](int n) {
    const std::string& d = dgs[static_cast<std::size_t>(n)];
    const std::string& g = bad[static_cast<std::size_t>(n) % bad.size()];
    (void)::sendto(fd, g.data(), g.size(), 0, reinterpret_cast<sockaddr*>(&to), sizeof to);
    (void)::sendto(fd, d.data(), d.size(), 0, reinterpret_cast<sockaddr*>(&to), sizeof to);
    pollfd p{fd, POLLIN, 0};
    return ::poll(&p, 1, 1000) == 1 && ::recv(fd, in, sizeof in, 0) > 0;
  };
  int answered = 0;
  for (int n = 0; n < 20; ++n) answered += cycle(n);  // the first datagram's note on stderr, warm-up
  g_allocs = 0;
  g_armed = true;
  for (int n = 20; n < 320; ++n) answered += cycle(n);
  g_armed = false;
  srv->stop();
  ::close(fd);
  EXPECT_EQ(answered, 320);
  EXPECT_EQ(g_allocs.load(), 0);
  EXPECT_EQ(srv->stats().cycles, 320u);
  EXPECT_EQ(srv->stats().malformed(), 320u);
  EXPECT_TRUE(srv->stats().balanced());
  EXPECT_GT(srv->stage_stats().tracking, 250u);
}

}  // namespace
