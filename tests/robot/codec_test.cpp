// The robot interfaces' wire formats and specs (drivers/robot): RSI's XML in and out, the ETHERNET
// configuration, EGM's messages, the rsi:// and egm:// specs.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <string>

#include "egm.pb.h"
#include "seamstream/drivers/robot_codec.hpp"
#include "seamstream/drivers/robot_server.hpp"

namespace dr = seamstream::drivers;

namespace {

dr::RobotBad rsi(const std::string& text, dr::RsiIn* in) {
  static dr::RsiCodec codec{dr::RsiConfig{}};
  std::string b = text;
  return codec.parse(b.data(), b.size(), in);
}

const char* kRob =
    "<Rob Type=\"KUKA\"><RIst X=\"812.3\" Y=\"-20.1\" Z=\"410.0\" A=\"0.0\" B=\"90.0\" C=\"0.0\"/>"
    "<RSol X=\"812.3\" Y=\"-20.1\" Z=\"410.0\" A=\"0.0\" B=\"90.0\" C=\"0.0\"/><Delay D=\"0\"/><IPOC>123456</IPOC></Rob>";

TEST(RobotRsi, ParsesRIstAndIpoc) {
  dr::RsiIn in;
  ASSERT_EQ(rsi(kRob, &in), dr::RobotBad::kNone);
  EXPECT_EQ(in.ipoc, 123456u);
  EXPECT_DOUBLE_EQ(in.tcp_mm[0], 812.3);
  EXPECT_DOUBLE_EQ(in.tcp_mm[1], -20.1);
  EXPECT_DOUBLE_EQ(in.tcp_mm[2], 410.0);
}

TEST(RobotRsi, RefusesBadDatagramsByReason) {
  dr::RsiIn in;
  const std::string rob = kRob;
  EXPECT_EQ(rsi(rob.substr(0, rob.size() / 2), &in), dr::RobotBad::kXml);
  EXPECT_EQ(rsi(rob.substr(0, rob.size() - 6), &in), dr::RobotBad::kXml);  // "</Rob>" cut off
  EXPECT_EQ(rsi("\x01\x02garbage<<", &in), dr::RobotBad::kXml);
  EXPECT_EQ(rsi("", &in), dr::RobotBad::kEmpty);
  std::string robot = rob;
  robot.replace(1, 3, "Robot");
  robot.replace(robot.size() - 4, 3, "Robot");
  EXPECT_EQ(rsi(robot, &in), dr::RobotBad::kRoot);
  EXPECT_EQ(rsi("<Rob><RIst X=\"1\" Y=\"2\" Z=\"3\"/></Rob>", &in), dr::RobotBad::kNoIpoc);
  EXPECT_EQ(rsi("<Rob><RIst X=\"1\" Y=\"2\" Z=\"3\"/><IPOC>12a</IPOC></Rob>", &in), dr::RobotBad::kNoIpoc);
  EXPECT_EQ(rsi("<Rob><RIst X=\"1\" Y=\"2\"/><IPOC>12</IPOC></Rob>", &in), dr::RobotBad::kNoPose);
  EXPECT_EQ(rsi("<Rob><RIst X=\"1\" Y=\"nan\" Z=\"3\"/><IPOC>12</IPOC></Rob>", &in), dr::RobotBad::kNoPose);
  EXPECT_EQ(rsi("<Rob><IPOC>12</IPOC></Rob>", &in), dr::RobotBad::kNoPose);
  EXPECT_EQ(rsi("<Rob><IPOC>1</IPOC></Rob><Rob/>", &in), dr::RobotBad::kRoot);  // two roots
  EXPECT_EQ(rsi(std::string(dr::kRobotMaxDatagram + 1, ' '), &in), dr::RobotBad::kOversize);
}

TEST(RobotRsi, AnswerEchoesIpocWithFourDecimals) {
  dr::RsiCodec c{dr::RsiConfig{}};
  char out[512];
  const double corr[3] = {0.0, 0.01234, -0.00004};  // the last one rounds to 0, written without a sign
  const std::size_t n = c.answer(corr, 123456, out, sizeof out);
  EXPECT_EQ(std::string(out, n),
            "<Sen Type=\"ImFree\"><RKorr X=\"0.0000\" Y=\"0.0123\" Z=\"0.0000\" A=\"0.0000\" B=\"0.0000\" C=\"0.0000\"/>"
            "<IPOC>123456</IPOC></Sen>");
  EXPECT_EQ(c.answer(corr, 1, out, 20), 0u);  // too small: nothing, not a cut answer
}

std::string write(const std::string& name, const std::string& text) {
  const std::string p = testing::TempDir() + name;
  std::ofstream(p) << text;
  return p;
}

const char* kEthernet =
    "<ROOT><CONFIG><IP_NUMBER>192.168.1.20</IP_NUMBER><PORT>49152</PORT><SENTYPE> SeamTrack </SENTYPE>"
    "<ONLYSEND>FALSE</ONLYSEND></CONFIG><SEND><ELEMENTS><ELEMENT TAG=\"DEF_RIst\" TYPE=\"DOUBLE\" INDX=\"INTERNAL\"/>"
    "<ELEMENT TAG=\"DEF_Delay\" TYPE=\"LONG\" INDX=\"INTERNAL\"/></ELEMENTS></SEND><RECEIVE><ELEMENTS>"
    "<ELEMENT TAG=\"Korr.Z\" TYPE=\"DOUBLE\" INDX=\"1\" HOLDON=\"1\"/><ELEMENT TAG=\"Korr.X\" TYPE=\"DOUBLE\" INDX=\"2\" HOLDON=\"1\"/>"
    "<ELEMENT TAG=\"Korr.Y\" TYPE=\"DOUBLE\" INDX=\"3\" HOLDON=\"1\"/></ELEMENTS></RECEIVE></ROOT>";

TEST(RobotRsi, ConfigNamesTypeElementAndAttributes) {
  dr::RsiConfig cfg;
  std::string err;
  ASSERT_TRUE(dr::load_rsi_config(write("eth.xml", kEthernet), &cfg, &err)) << err;
  EXPECT_EQ(cfg.sen_type, "SeamTrack");
  EXPECT_EQ(cfg.corr_element, "Korr");
  dr::RsiCodec c(cfg);
  char out[512];
  const double corr[3] = {1, 2, 3};
  const std::size_t n = c.answer(corr, 7, out, sizeof out);
  EXPECT_EQ(std::string(out, n), "<Sen Type=\"SeamTrack\"><Korr Z=\"3.0000\" X=\"1.0000\" Y=\"2.0000\"/><IPOC>7</IPOC></Sen>");
}

TEST(RobotRsi, ConfigErrorsSayWhat) {
  dr::RsiConfig cfg;
  std::string err;
  std::string t = kEthernet;
  EXPECT_FALSE(dr::load_rsi_config(write("a.xml", t.substr(0, 100)), &cfg, &err));
  EXPECT_NE(err.find("not XML"), std::string::npos) << err;
  std::string two = t;
  two.replace(two.find("Korr.Y"), 6, "DiO.Y1");
  EXPECT_FALSE(dr::load_rsi_config(write("b.xml", two), &cfg, &err));
  EXPECT_NE(err.find("beside"), std::string::npos) << err;
  std::string nori = t;
  nori.replace(nori.find("DEF_RIst"), 8, "DEF_RSol");
  EXPECT_FALSE(dr::load_rsi_config(write("c.xml", nori), &cfg, &err));
  EXPECT_NE(err.find("DEF_RIst"), std::string::npos) << err;
  std::string nosen = t;
  nosen.replace(nosen.find("SENTYPE"), 7, "SENTYPX");
  nosen.replace(nosen.find("/SENTYPE"), 8, "/SENTYPX");
  EXPECT_FALSE(dr::load_rsi_config(write("d.xml", nosen), &cfg, &err));
  EXPECT_NE(err.find("SENTYPE"), std::string::npos) << err;
  EXPECT_FALSE(dr::load_rsi_config(testing::TempDir() + "none.xml", &cfg, &err));
}

std::string egm_robot(std::uint32_t seqno, abb::egm::EgmHeader::MessageType t, bool orient = true) {
  abb::egm::EgmRobot r;
  r.mutable_header()->set_seqno(seqno);
  r.mutable_header()->set_tm(5000);
  r.mutable_header()->set_mtype(t);
  auto* p = r.mutable_feedback()->mutable_cartesian();
  p->mutable_pos()->set_x(800);
  p->mutable_pos()->set_y(-1.5);
  p->mutable_pos()->set_z(400.25);
  if (orient) {
    p->mutable_orient()->set_u0(0);
    p->mutable_orient()->set_u1(1);
    p->mutable_orient()->set_u2(0);
    p->mutable_orient()->set_u3(0);
  }
  return r.SerializeAsString();
}

TEST(RobotEgm, ParsesFeedbackAndToolAxis) {
  dr::EgmCodec c;
  dr::EgmIn in;
  const std::string m = egm_robot(17, abb::egm::EgmHeader::MSGTYPE_DATA);
  ASSERT_EQ(c.parse(reinterpret_cast<const std::uint8_t*>(m.data()), m.size(), &in), dr::RobotBad::kNone);
  EXPECT_EQ(in.seqno, 17u);
  EXPECT_EQ(in.tm, 5000u);
  EXPECT_DOUBLE_EQ(in.tcp_mm[1], -1.5);
  EXPECT_DOUBLE_EQ(in.tcp_mm[2], 400.25);
  ASSERT_TRUE(in.have_orient);
  // 180 degrees about x: the tool points down.
  EXPECT_NEAR(in.tool_z[0], 0, 1e-12);
  EXPECT_NEAR(in.tool_z[1], 0, 1e-12);
  EXPECT_NEAR(in.tool_z[2], -1, 1e-12);
  const std::string cmd = egm_robot(1, abb::egm::EgmHeader::MSGTYPE_COMMAND);
  EXPECT_EQ(c.parse(reinterpret_cast<const std::uint8_t*>(cmd.data()), cmd.size(), &in), dr::RobotBad::kNoHeader);
  const std::string cut = m.substr(0, m.size() - 3);
  EXPECT_EQ(c.parse(reinterpret_cast<const std::uint8_t*>(cut.data()), cut.size(), &in), dr::RobotBad::kProtobuf);
  EXPECT_EQ(c.parse(nullptr, 0, &in), dr::RobotBad::kEmpty);
}

TEST(RobotEgm, AnswerIsAPathCorrection) {
  dr::EgmCodec c;
  std::uint8_t out[256];
  const std::size_t n = c.answer(42, 1234, 0.25, -0.5, 37, out, sizeof out);
  ASSERT_GT(n, 0u);
  abb::egm::EgmSensorPathCorr m;
  ASSERT_TRUE(m.ParseFromArray(out, static_cast<int>(n)));
  EXPECT_EQ(m.header().seqno(), 42u);
  EXPECT_EQ(m.header().tm(), 1234u);
  EXPECT_EQ(m.header().mtype(), abb::egm::EgmHeader::MSGTYPE_PATH_CORRECTION);
  EXPECT_EQ(m.pathcorr().pos().x(), 0.0);
  EXPECT_EQ(m.pathcorr().pos().y(), 0.25);
  EXPECT_EQ(m.pathcorr().pos().z(), -0.5);
  EXPECT_EQ(m.pathcorr().age(), 37u);
  EXPECT_EQ(c.answer(1, 1, 0, 0, 0, out, 4), 0u);
}

TEST(RobotSpec, ParsesAndRefuses) {
  dr::RobotSpec s;
  std::string err;
  ASSERT_TRUE(dr::parse_robot_spec("rsi://127.0.0.1:49152?side=1&mode=absolute&gain=0.5&lag=3&on_loss=ramp", &s, &err)) << err;
  EXPECT_EQ(s.kind, dr::RobotSpec::Kind::kRsi);
  EXPECT_EQ(s.port, 49152);
  EXPECT_EQ(s.ip, 0x7F000001u);
  EXPECT_EQ(s.cc.side, 1);
  EXPECT_EQ(s.cc.mode, seamstream::robot::CorrMode::kAbsolute);
  EXPECT_EQ(s.cc.lag_cycles, 3);
  EXPECT_FLOAT_EQ(s.cc.gain, 0.5f);
  EXPECT_EQ(s.cc.on_loss, seamstream::robot::OnLoss::kRampToZero);
  ASSERT_TRUE(dr::parse_robot_spec("egm://0.0.0.0:6510", &s, &err)) << err;
  EXPECT_EQ(s.cc.mode, seamstream::robot::CorrMode::kAbsolute);
  for (const char* bad : {"tcp://1.2.3.4:5", "rsi://1.2.3.4", "rsi://host:5", "rsi://1.2.3.4:99999", "rsi://1.2.3.4:5?side=2",
                          "rsi://1.2.3.4:5?gain=0", "rsi://1.2.3.4:5?lag=6", "rsi://1.2.3.4:5?colour=red", "egm://1.2.3.4:5?mode=relative",
                          "egm://1.2.3.4:5?config=x.xml", "rsi://1.2.3.4:5?side"}) {
    EXPECT_FALSE(dr::parse_robot_spec(bad, &s, &err)) << bad;
    EXPECT_FALSE(err.empty());
  }
}

// A datagram stored between the idle check's reading of the clock and of the last datagram's time
// is later than "now": not a silence (the unsigned difference wrapped to 584 years, and `run` ended
// its answers to a robot still cycling: a closed loop under the sanitizers, 100 late answers).
TEST(RobotServer, ADatagramAfterTheClockReadIsNotASilence) {
  EXPECT_FALSE(dr::silent_for(1000, 1001, 400));
  EXPECT_FALSE(dr::silent_for(1000, 700, 400));
  EXPECT_TRUE(dr::silent_for(1100, 700, 400));
}

}  // namespace
