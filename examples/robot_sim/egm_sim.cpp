// seamstream_egm_sim: an ABB EGM (Externally Guided Motion, protobuf over UDP)
// robot controller simulator in path correction mode. It plays the controller:
// every SampleRate it sends an EgmRobot message to the sensor and applies the
// latest EgmSensorPathCorr as an offset from the programmed path, in path
// coordinates (x along the motion, z along the tool, y = z cross x).
// Written from the public protocol description only; see README.md.
#include <cmath>
#include <cstdio>
#include <random>
#include <string>

#include "egm_sim.pb.h"
#include "sim_common.hpp"

using namespace robot_sim;
namespace pb = robot_sim::egm;

namespace {

const char* kUsage =
    "seamstream_egm_sim: ABB EGM path-correction robot controller simulator (protobuf over UDP)\n"
    "\n"
    "  --sensor HOST:PORT        where the sensor listens (default 127.0.0.1:6510; loopback only)\n"
    "  --start X,Y,Z             start of the programmed line, mm, base frame (default 800,0,400)\n"
    "  --dir DX,DY,DZ            travel direction (default 1,0,0; normalised)\n"
    "  --tool-dir TX,TY,TZ       tool direction (default 0,0,-1: pointing down)\n"
    "  --speed MM_S              10..100 (default 50)\n"
    "  --cycles N | --length MM  how long (default --length 100)\n"
    "  --cycle-ms MS             EGMActMove SampleRate, a multiple of 4 (default 48)\n"
    "  --lag K                   0..5 extra cycles before a correction shows in feedBack (default 0)\n"
    "  --time-scale F            run F times faster than real time (tm still grows by the cycle)\n"
    "  --max-late N              stop (exit 3) after N consecutive cycles without an answer (default 100)\n"
    "  --corr-limit MM           stop (exit 4) when |correction| exceeds MM (default 50; 0 none)\n"
    "  --max-age MS              drop corrections older than MS (default 0: accept any age)\n"
    "  --log FILE.csv            one row per cycle\n"
    "  --garbage-every N         every Nth cycle also send a malformed datagram (rotating kinds)\n"
    "  --garbage-order before|after   garbage before (default) or after the cycle's message\n"
    "  --silent-at C --silent-for D   send nothing for D cycles from cycle C\n"
    "  --restart-at C            new socket (another source port) at cycle C\n"
    "  --restart-counter continue|reset   seqno/tm continue (default) or restart\n"
    "  --second-source-every N   every Nth cycle a valid-looking EgmRobot from a second robot address\n"
    "  --second-source-ip IP     its address (default 127.0.0.2)\n"
    "  --truth FILE.csv          travel_mm,y,z polyline of the true seam (base Y,Z); RMS/max in the summary\n"
    "  --settle-mm MM            travel excluded from the truth figures (default 20)\n"
    "  --verbose                 progress on stderr\n"
    "Prints a JSON summary on stdout. Exit 0 ok, 2 setup error, 3 too many late answers, 4 correction limit.\n";

void set_pose(pb::EgmPose* pose, const V3& p, const std::array<double, 4>& q, const std::array<double, 3>& abc) {
  auto* pos = pose->mutable_pos();
  pos->set_x(p.x);
  pos->set_y(p.y);
  pos->set_z(p.z);
  auto* o = pose->mutable_orient();
  o->set_u0(q[0]);
  o->set_u1(q[1]);
  o->set_u2(q[2]);
  o->set_u3(q[3]);
  // Euler angles as ZYX: z is the rotation about base Z applied first, then y, then x.
  auto* e = pose->mutable_euler();
  e->set_x(abc[2]);
  e->set_y(abc[1]);
  e->set_z(abc[0]);
}

class Egm : public Protocol {
 public:
  Egm(const Options& o, uint32_t max_age)
      : o_(o), q_(o.frame.quaternion()), abc_(o.frame.kuka_abc()), max_age_(max_age), rng_(4242) {}

  std::string name() const override { return "abb_egm/path_correction"; }

  std::string robot_message(uint32_t seqno, uint32_t tm, const V3& actual, const V3& commanded) {
    pb::EgmRobot m;
    auto* h = m.mutable_header();
    h->set_seqno(seqno);
    h->set_tm(tm);
    h->set_mtype(pb::EgmHeader::MSGTYPE_DATA);
    set_pose(m.mutable_feedback()->mutable_cartesian(), actual, q_, abc_);
    set_pose(m.mutable_planned()->mutable_cartesian(), commanded, q_, abc_);
    return m.SerializeAsString();
  }

  std::string datagram(const CycleState& s) override {
    return robot_message(s.seqno, static_cast<uint32_t>(s.counter), s.actual, s.commanded);
  }

  std::vector<std::string> garbage_kinds() const override {
    return {"truncated_protobuf", "random_bytes", "empty", "rsi_xml", "oversize"};
  }

  std::string garbage(const std::string& kind, const CycleState& s) override {
    if (kind == "truncated_protobuf") {
      std::string d = datagram(s);
      return d.substr(0, d.size() / 2 + 1);
    }
    if (kind == "empty") return {};
    if (kind == "rsi_xml")
      return "<Rob Type=\"KUKA\"><RIst X=\"0\" Y=\"0\" Z=\"0\" A=\"0\" B=\"0\" C=\"0\"/><IPOC>" +
             std::to_string(s.counter) + "</IPOC></Rob>";
    std::uniform_int_distribution<int> len(8, 600), byte(0, 255);
    std::string d(kind == "oversize" ? size_t{70 * 1024} : static_cast<size_t>(len(rng_)), '\0');
    for (auto& c : d) c = static_cast<char>(byte(rng_));
    return d;
  }

  std::string second_source(const CycleState& s) override {
    const V3 off{0.0, 250.0, 0.0};
    return robot_message(second_seq_++, static_cast<uint32_t>(s.counter) + 333u, s.actual + off, s.commanded + off);
  }

  Answer decode(const char* data, size_t len, const CycleState&) override {
    Answer a;
    pb::EgmSensorPathCorr m;
    if (!m.ParseFromArray(data, static_cast<int>(len))) { a.why = "not_EgmSensorPathCorr"; return a; }
    if (!m.has_header() || !m.header().has_mtype()) { a.why = "no_header_mtype"; return a; }
    if (m.header().mtype() != pb::EgmHeader::MSGTYPE_PATH_CORRECTION) { a.why = "mtype_not_path_correction"; return a; }
    if (!m.has_pathcorr()) { a.why = "no_pathCorr"; return a; }
    const auto& pc = m.pathcorr();
    const double x = pc.pos().x(), y = pc.pos().y(), z = pc.pos().z();
    if (!std::isfinite(x) || !std::isfinite(y) || !std::isfinite(z)) { a.why = "not_finite"; return a; }
    if (max_age_ > 0 && pc.age() > max_age_) { a.why = "too_old"; return a; }
    if (m.header().has_seqno()) {
      if (have_seq_ && m.header().seqno() <= last_seq_) ++seq_not_increasing_;
      have_seq_ = true;
      last_seq_ = m.header().seqno();
    }
    if (x != 0.0) ++x_ignored_;
    max_age_seen_ = std::max(max_age_seen_, pc.age());
    age_sum_ += pc.age();
    ++valid_;
    a.kind = AnswerKind::valid;
    a.raw = {x, y, z};
    return a;
  }

  // Path correction: the latest (y, z) in path coordinates is the offset from the programmed path.
  // The x component (along the path) is not applied.
  void apply(const Answer& a, V3& total) override { total = o_.frame.to_base({0.0, a.raw.y, a.raw.z}); }
  bool latest_wins() const override { return true; }

  std::vector<std::string> summary_fields() const override {
    char b[64];
    std::snprintf(b, sizeof b, "%.3f", valid_ ? static_cast<double>(age_sum_) / static_cast<double>(valid_) : 0.0);
    return {"\"path_x_ignored\": " + std::to_string(x_ignored_), "\"max_age_ms\": " + std::to_string(max_age_seen_),
            "\"mean_age_ms\": " + std::string(b), "\"sensor_seqno_not_increasing\": " + std::to_string(seq_not_increasing_)};
  }

 private:
  const Options& o_;
  std::array<double, 4> q_;
  std::array<double, 3> abc_;
  uint32_t max_age_;
  std::mt19937 rng_;
  uint32_t second_seq_ = 0;
  bool have_seq_ = false;
  uint32_t last_seq_ = 0;
  long seq_not_increasing_ = 0, x_ignored_ = 0, valid_ = 0;
  uint32_t max_age_seen_ = 0;
  uint64_t age_sum_ = 0;
};

}  // namespace

int main(int argc, char** argv) {
  GOOGLE_PROTOBUF_VERIFY_VERSION;
  long max_age = 0;
  auto opts = parse_options(
      argc, argv, "egm", "127.0.0.1:6510", 48, {"--max-age"},
      [&](const std::string& n, const std::string& v) {
        if (n != "--max-age") return false;
        double d = 0;
        if (!parse_double(v, d) || d < 0 || d > 1e9) return false;
        max_age = static_cast<long>(d);
        return true;
      },
      kUsage);
  if (!opts) return 2;
  Egm egm(*opts, static_cast<uint32_t>(max_age));
  const int rc = run(*opts, egm);
  google::protobuf::ShutdownProtobufLibrary();
  return rc;
}
