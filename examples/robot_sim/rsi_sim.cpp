// seamstream_rsi_sim: a KUKA RSI (Ethernet, XML over UDP) robot controller
// simulator. It plays the controller: every cycle it sends a <Rob> datagram
// with the actual and commanded TCP pose and the IPOC counter to the sensor,
// expects a <Sen> answer echoing the IPOC before the next cycle, and moves its
// TCP by the RKorr corrections (relative or absolute, base frame).
// Written from the public protocol description only; see README.md.
#include <cmath>
#include <cstdio>
#include <cstring>
#include <random>
#include <set>
#include <string>

#include <pugixml.hpp>

#include "sim_common.hpp"

using namespace robot_sim;

namespace {

const char* kUsage =
    "seamstream_rsi_sim: KUKA RSI robot controller simulator (XML over UDP, the robot is the client)\n"
    "\n"
    "  --sensor HOST:PORT        where the sensor listens (default 127.0.0.1:49152; loopback only)\n"
    "  --mode relative|absolute  RKorr is added every cycle (relative, default) or is the total offset\n"
    "  --sen-type NAME           the expected <Sen Type=...> (default ImFree); others are dropped\n"
    "  --start X,Y,Z             start of the programmed line, mm, base frame (default 800,0,400)\n"
    "  --dir DX,DY,DZ            travel direction (default 1,0,0; normalised)\n"
    "  --tool-dir TX,TY,TZ       tool direction (default 0,0,-1: pointing down)\n"
    "  --speed MM_S              10..100 (default 50)\n"
    "  --cycles N | --length MM  how long (default --length 100)\n"
    "  --cycle-ms 4|12           the RSI cycle (default 4)\n"
    "  --lag K                   0..5 extra cycles before a correction shows in RIst (default 0)\n"
    "  --time-scale F            run F times faster than real time (IPOC still grows by the cycle)\n"
    "  --max-late N              stop (exit 3) after N consecutive late cycles (default 100)\n"
    "  --corr-limit MM           stop (exit 4) when |total correction| exceeds MM (default 50; 0 none)\n"
    "  --log FILE.csv            one row per cycle\n"
    "  --garbage-every N         every Nth cycle also send a malformed datagram (rotating kinds)\n"
    "  --garbage-order before|after   garbage before (default) or after the cycle's datagram\n"
    "  --silent-at C --silent-for D   send nothing for D cycles from cycle C\n"
    "  --restart-at C            new socket (another source port) at cycle C\n"
    "  --restart-counter continue|reset   IPOC continues (default) or restarts from a new base\n"
    "  --second-source-every N   every Nth cycle a valid-looking <Rob> from a second robot address\n"
    "  --second-source-ip IP     its address (default 127.0.0.2)\n"
    "  --truth FILE.csv          travel_mm,y,z polyline of the true seam (base Y,Z); RMS/max in the summary\n"
    "  --settle-mm MM            travel excluded from the truth figures (default 20)\n"
    "  --verbose                 progress on stderr\n"
    "Prints a JSON summary on stdout. Exit 0 ok, 2 setup error, 3 too many late answers, 4 correction limit.\n";

std::string num(double v) {
  char b[48];
  if (std::fabs(v) < 5e-5) v = 0.0;  // no "-0.0000"
  std::snprintf(b, sizeof b, "%.4f", v);
  return b;
}

std::string pose_attrs(const V3& p, const std::array<double, 3>& abc) {
  return "X=\"" + num(p.x) + "\" Y=\"" + num(p.y) + "\" Z=\"" + num(p.z) + "\" A=\"" + num(abc[0]) + "\" B=\"" +
         num(abc[1]) + "\" C=\"" + num(abc[2]) + "\"";
}

class Rsi : public Protocol {
 public:
  Rsi(const Options& o, bool relative, std::string sen_type)
      : relative_(relative), sen_type_(std::move(sen_type)), abc_(o.frame.kuka_abc()), rng_(12345) {}

  std::string name() const override { return relative_ ? "kuka_rsi/relative" : "kuka_rsi/absolute"; }

  std::string body(const CycleState& s, const V3& actual, const V3& commanded, uint64_t ipoc, bool with_ipoc,
                   const char* root) {
    std::string d = std::string("<") + root + " Type=\"KUKA\">";
    d += "<RIst " + pose_attrs(actual, abc_) + "/>";
    d += "<RSol " + pose_attrs(commanded, abc_) + "/>";
    d += "<Delay D=\"" + std::to_string(s.late_total) + "\"/>";
    if (with_ipoc) d += "<IPOC>" + std::to_string(ipoc) + "</IPOC>";
    d += std::string("</") + root + ">";
    return d;
  }

  std::string datagram(const CycleState& s) override {
    sent_ipocs_.insert(s.counter);
    return body(s, s.actual, s.commanded, s.counter, true, "Rob");
  }

  std::vector<std::string> garbage_kinds() const override {
    return {"truncated_xml", "wrong_root", "missing_ipoc", "random_bytes", "oversize"};
  }

  std::string garbage(const std::string& kind, const CycleState& s) override {
    if (kind == "truncated_xml") {
      std::string d = body(s, s.actual, s.commanded, s.counter, true, "Rob");
      return d.substr(0, d.size() / 2);
    }
    if (kind == "wrong_root") return body(s, s.actual, s.commanded, kGarbageIpoc, true, "Robot");
    if (kind == "missing_ipoc") return body(s, s.actual, s.commanded, 0, false, "Rob");
    if (kind == "random_bytes") {
      std::uniform_int_distribution<int> len(16, 600), byte(0, 255);
      std::string d(static_cast<size_t>(len(rng_)), '\0');
      for (auto& c : d) c = static_cast<char>(byte(rng_));
      return d;
    }
    // oversize: a well-formed <Rob> padded past what one UDP datagram can carry (cut to 65507 bytes by the sender).
    std::string d = "<Rob Type=\"KUKA\"><RIst " + pose_attrs(s.actual, abc_) + "/><!--";
    d.append(70 * 1024, 'x');
    d += "--><IPOC>" + std::to_string(kGarbageIpoc) + "</IPOC></Rob>";
    return d;
  }

  std::string second_source(const CycleState& s) override {
    const V3 off{0.0, 250.0, 0.0};
    return body(s, s.actual + off, s.commanded + off, s.counter + 7000000u, true, "Rob");
  }

  Answer decode(const char* data, size_t len, const CycleState& s) override {
    Answer a;
    pugi::xml_document doc;
    const auto res = doc.load_buffer(data, len, pugi::parse_default, pugi::encoding_utf8);
    if (!res) { a.why = "not_xml"; return a; }
    const auto root = doc.document_element();
    if (std::strcmp(root.name(), "Sen") != 0) { a.why = "root_not_Sen"; return a; }
    if (sen_type_ != root.attribute("Type").value()) { a.why = "wrong_sen_type"; return a; }
    const auto ipoc_node = root.child("IPOC");
    if (!ipoc_node) { a.why = "no_ipoc"; return a; }
    const std::string ipoc_text = ipoc_node.text().get();
    char* end = nullptr;
    const unsigned long long ipoc = std::strtoull(ipoc_text.c_str(), &end, 10);
    if (ipoc_text.empty() || *end != '\0') { a.why = "bad_ipoc"; return a; }
    const auto k = root.child("RKorr");
    if (!k) { a.why = "no_rkorr"; return a; }
    double v[6] = {0, 0, 0, 0, 0, 0};
    const char* names[6] = {"X", "Y", "Z", "A", "B", "C"};
    for (int i = 0; i < 6; ++i) {
      const auto at = k.attribute(names[i]);
      if (!at) continue;  // an absent attribute is 0
      if (!parse_double(at.value(), v[i])) { a.why = "bad_number"; return a; }
    }
    if (ipoc != s.counter) {
      if (ipoc == kGarbageIpoc) a.kind = AnswerKind::garbage_echo;
      else if (sent_ipocs_.count(ipoc)) a.kind = AnswerKind::stale;
      else a.why = "unknown_ipoc";
      return a;
    }
    if (v[3] != 0 || v[4] != 0 || v[5] != 0) ++abc_nonzero_;
    a.kind = AnswerKind::valid;
    a.raw = {v[0], v[1], v[2]};
    return a;
  }

  void apply(const Answer& a, V3& total) override {
    if (relative_) total = total + a.raw;
    else total = a.raw;
  }
  bool latest_wins() const override { return false; }

  std::vector<std::string> summary_fields() const override {
    return {"\"mode\": \"" + std::string(relative_ ? "relative" : "absolute") + "\"",
            "\"sen_type\": \"" + sen_type_ + "\"",
            "\"orientation_corrections_ignored\": " + std::to_string(abc_nonzero_)};
  }

 private:
  static constexpr uint64_t kGarbageIpoc = 999999999ull;
  bool relative_;
  std::string sen_type_;
  std::array<double, 3> abc_;
  std::mt19937 rng_;
  std::set<uint64_t> sent_ipocs_;
  long abc_nonzero_ = 0;
};

}  // namespace

int main(int argc, char** argv) {
  bool relative = true;
  std::string sen_type = "ImFree";
  auto opts = parse_options(
      argc, argv, "rsi", "127.0.0.1:49152", 4, {"--mode", "--sen-type"},
      [&](const std::string& n, const std::string& v) {
        if (n == "--mode") {
          if (v != "relative" && v != "absolute") return false;
          relative = v == "relative";
          return true;
        }
        if (n == "--sen-type") {
          if (v.empty()) return false;
          sen_type = v;
          return true;
        }
        return false;
      },
      kUsage);
  if (!opts) return 2;
  Rsi rsi(*opts, relative, sen_type);
  return run(*opts, rsi);
}
