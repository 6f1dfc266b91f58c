// KUKA RSI's XML (robot_codec.hpp): pugixml in place, its memory a fixed pool.
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <mutex>
#include <sstream>

#include <pugixml.hpp>

#include "seamstream/drivers/robot_codec.hpp"

namespace seamstream::drivers {

namespace {

// pugixml's allocation functions are process-wide: every document of this process lives in this
// pool. A bump allocator that starts again whenever every block has been given back (one document
// at a time: the codec's reused document frees its pages when it loads the next datagram).
struct Pool {
  static constexpr std::size_t kBytes = std::size_t{512} * 1024;
  alignas(16) unsigned char mem[kBytes];
  std::size_t used = 0, live = 0;
  std::uint64_t failures = 0;
  std::mutex mu;  // the config is read on the main thread, datagrams on the robot's
};
Pool g_pool;

void* pool_alloc(std::size_t n) {
  std::lock_guard<std::mutex> lock(g_pool.mu);
  n = (n + 15) & ~static_cast<std::size_t>(15);
  if (n > Pool::kBytes - g_pool.used) {
    ++g_pool.failures;
    return nullptr;  // pugixml reports status_out_of_memory
  }
  void* p = g_pool.mem + g_pool.used;
  g_pool.used += n;
  ++g_pool.live;
  return p;
}
void pool_free(void* p) {
  if (p == nullptr) return;
  std::lock_guard<std::mutex> lock(g_pool.mu);
  if (g_pool.live != 0 && --g_pool.live == 0) g_pool.used = 0;
}
void install_pool() {
  static std::once_flag once;
  std::call_once(once, [] {
    std::memset(g_pool.mem, 0, Pool::kBytes);  // its pages touched now, not on the robot's first cycle
    pugi::set_memory_management_functions(pool_alloc, pool_free);
  });
}

bool number(const char* s, double* v) {
  if (s == nullptr || *s == '\0') return false;
  char* end = nullptr;
  errno = 0;
  const double d = std::strtod(s, &end);
  while (*end == ' ') ++end;
  if (*end != '\0' || errno == ERANGE || !std::isfinite(d)) return false;
  *v = d;
  return true;
}

// The IPOC's text: digits (spaces around allowed), at most 19 of them.
bool ipoc_value(const char* s, std::uint64_t* v) {
  while (*s == ' ' || *s == '\n' || *s == '\t' || *s == '\r') ++s;
  std::uint64_t x = 0;
  int digits = 0;
  for (; *s >= '0' && *s <= '9'; ++s) {
    if (++digits > 19) return false;
    x = x * 10 + static_cast<std::uint64_t>(*s - '0');
  }
  while (*s == ' ' || *s == '\n' || *s == '\t' || *s == '\r') ++s;
  if (digits == 0 || *s != '\0') return false;
  *v = x;
  return true;
}

}  // namespace

const char* robot_bad_name(RobotBad b) noexcept {
  switch (b) {
    case RobotBad::kNone: return "none";
    case RobotBad::kOversize: return "oversize";
    case RobotBad::kEmpty: return "empty";
    case RobotBad::kXml: return "not_xml";
    case RobotBad::kRoot: return "wrong_root";
    case RobotBad::kNoIpoc: return "missing_ipoc";
    case RobotBad::kNoPose: return "missing_pose";
    case RobotBad::kProtobuf: return "not_protobuf";
    case RobotBad::kNoHeader: return "bad_header";
    case RobotBad::kCount: break;
  }
  return "?";
}

bool load_rsi_config(const std::string& path, RsiConfig* cfg, std::string* err) {
  install_pool();
  std::ifstream f(path, std::ios::binary);
  if (!f) return *err = path + ": cannot read the RSI configuration", false;
  std::stringstream ss;
  ss << f.rdbuf();
  std::string text = ss.str();
  pugi::xml_document doc;
  const pugi::xml_parse_result r = doc.load_buffer_inplace(text.data(), text.size());
  if (!r) return *err = path + ": not XML (" + r.description() + " at byte " + std::to_string(r.offset) + ")", false;
  const pugi::xml_node root = doc.document_element();
  const pugi::xml_node sentype = root.child("CONFIG").child("SENTYPE");
  if (!sentype) return *err = path + ": no CONFIG/SENTYPE (the <Sen Type> the controller expects)", false;
  RsiConfig c;
  c.sen_type = sentype.child_value();
  while (!c.sen_type.empty() && std::isspace(static_cast<unsigned char>(c.sen_type.back()))) c.sen_type.pop_back();
  while (!c.sen_type.empty() && std::isspace(static_cast<unsigned char>(c.sen_type.front()))) c.sen_type.erase(0, 1);
  if (c.sen_type.empty() || c.sen_type.find_first_of("\"<>&") != std::string::npos)
    return *err = path + ": CONFIG/SENTYPE is empty or not a plain name", false;
  c.corr_element.clear();
  c.corr_attrs.clear();
  for (pugi::xml_node e : root.child("RECEIVE").child("ELEMENTS").children("ELEMENT")) {
    const std::string tag = e.attribute("TAG").value();
    const auto dot = tag.find('.');
    if (dot == std::string::npos || dot == 0 || dot + 1 == tag.size())
      return err->assign(path).append(": RECEIVE element '").append(tag).append("' is not ELEMENT.ATTRIBUTE (seamstream sends one correction element)"), false;
    const std::string el = tag.substr(0, dot), at = tag.substr(dot + 1);
    if (!c.corr_element.empty() && el != c.corr_element)
      return err->assign(path).append(": RECEIVE names '").append(el).append("' beside '").append(c.corr_element)
                 .append("': seamstream sends the correction element only"), false;
    c.corr_element = el;
    c.corr_attrs.push_back(at);
  }
  const auto has = [&](const char* a) {
    for (const auto& x : c.corr_attrs)
      if (x == a) return true;
    return false;
  };
  if (c.corr_element.empty() || !has("X") || !has("Y") || !has("Z"))
    return *err = path + ": RECEIVE has no correction element with X, Y and Z (e.g. TAG=\"RKorr.X\")", false;
  bool actual = false;
  for (pugi::xml_node e : root.child("SEND").child("ELEMENTS").children("ELEMENT")) {
    const std::string tag = e.attribute("TAG").value();
    if (tag == "DEF_RIst") actual = true;
  }
  if (!actual) return *err = path + ": SEND has no DEF_RIst: seamstream needs the actual TCP pose every cycle", false;
  *cfg = c;
  return true;
}

struct RsiCodec::Impl {
  pugi::xml_document doc;
};

RsiCodec::RsiCodec(RsiConfig cfg) : cfg_(std::move(cfg)) {
  install_pool();
  impl_ = std::make_unique<Impl>();
}
RsiCodec::~RsiCodec() = default;

std::uint64_t RsiCodec::pool_failures() noexcept {
  std::lock_guard<std::mutex> lock(g_pool.mu);
  return g_pool.failures;
}

RobotBad RsiCodec::parse(char* buf, std::size_t n, RsiIn* out) noexcept {
  if (n == 0) return RobotBad::kEmpty;
  if (n > kRobotMaxDatagram) return RobotBad::kOversize;
  const pugi::xml_parse_result r = impl_->doc.load_buffer_inplace(buf, n, pugi::parse_minimal, pugi::encoding_utf8);
  if (!r) return RobotBad::kXml;
  const pugi::xml_node root = impl_->doc.document_element();
  if (std::strcmp(root.name(), "Rob") != 0 || root.next_sibling()) return RobotBad::kRoot;
  if (!ipoc_value(root.child("IPOC").child_value(), &out->ipoc)) return RobotBad::kNoIpoc;
  const pugi::xml_node ist = root.child(cfg_.actual.c_str());
  if (!ist) return RobotBad::kNoPose;
  static const char* const kAxes[3] = {"X", "Y", "Z"};
  for (int i = 0; i < 3; ++i)
    if (!number(ist.attribute(kAxes[i]).value(), &out->tcp_mm[i])) return RobotBad::kNoPose;
  return RobotBad::kNone;
}

std::size_t RsiCodec::answer(const double corr_mm[3], std::uint64_t ipoc, char* out, std::size_t cap) const noexcept {
  std::size_t at = 0;
  const auto put = [&](const char* fmt, auto... a) {
    if (at >= cap) return;
    const int k = std::snprintf(out + at, cap - at, fmt, a...);
    at = k < 0 ? cap : at + static_cast<std::size_t>(k);
  };
  put("<Sen Type=\"%s\"><%s", cfg_.sen_type.c_str(), cfg_.corr_element.c_str());
  for (const std::string& a : cfg_.corr_attrs) {
    double v = 0;
    if (a == "X") v = corr_mm[0];
    else if (a == "Y") v = corr_mm[1];
    else if (a == "Z") v = corr_mm[2];
    if (std::fabs(v) < 5e-5) v = 0.0;  // no "-0.0000"
    put(" %s=\"%.4f\"", a.c_str(), v);
  }
  put("/><IPOC>%llu</IPOC></Sen>", static_cast<unsigned long long>(ipoc));
  return at < cap ? at : 0;
}

}  // namespace seamstream::drivers
