// rsi:// and egm:// specs (robot_server.hpp).
#include <arpa/inet.h>

#include <cmath>
#include <cstdlib>

#include "seamstream/drivers/robot_server.hpp"

namespace seamstream::drivers {

namespace {

bool to_double(const std::string& v, double lo, double hi, double* out) {
  char* end = nullptr;
  const double d = std::strtod(v.c_str(), &end);
  if (v.empty() || *end != '\0' || !std::isfinite(d) || d < lo || d > hi) return false;
  *out = d;
  return true;
}

// One key=value of the query into the stage's configuration; false when the key is unknown or the
// value out of range (*err says which).
bool apply(RobotSpec* s, const std::string& k, const std::string& v, std::string* err) {
  robot::CorrectionConfig& c = s->cc;
  double d = 0;
  const auto num = [&](double lo, double hi) {
    if (to_double(v, lo, hi, &d)) return true;
    *err = "'" + k + "=" + v + "': not a number in " + std::to_string(lo) + ".." + std::to_string(hi);
    return false;
  };
  if (k == "config") {
    if (s->kind != RobotSpec::Kind::kRsi) return *err = "config= is RSI's ETHERNET XML: egm:// has none", false;
    s->config = v;
  } else if (k == "side") {
    if (v != "-1" && v != "1") return *err = "side=" + v + ": -1 or 1 (the seam CSV's side)", false;
    c.side = static_cast<std::int8_t>(v == "1" ? 1 : -1);
  } else if (k == "mode") {
    if (v != "relative" && v != "absolute") return *err = "mode=" + v + ": relative or absolute", false;
    if (s->kind == RobotSpec::Kind::kEgm && v != "absolute")
      return *err = "mode=relative: EGM's path correction is the total offset (absolute)", false;
    c.mode = v == "relative" ? robot::CorrMode::kRelative : robot::CorrMode::kAbsolute;
  } else if (k == "on_loss") {
    if (v != "hold" && v != "ramp") return *err = "on_loss=" + v + ": hold or ramp", false;
    c.on_loss = v == "hold" ? robot::OnLoss::kHold : robot::OnLoss::kRampToZero;
  } else if (k == "lag") {
    if (v == "auto") c.lag_cycles = -1;
    else if (num(0, robot::kMaxLag) && d == std::floor(d)) c.lag_cycles = static_cast<std::int8_t>(d);
    else return *err = "lag=" + v + ": auto or 0.." + std::to_string(robot::kMaxLag), false;
  } else if (k == "gain") {
    if (!num(0.01, 1)) return false;
    c.gain = static_cast<float>(d);
  } else if (k == "deadband_mm") {
    if (!num(0, 10)) return false;
    c.deadband_mm = static_cast<float>(d);
  } else if (k == "max_step_mm") {
    if (!num(0.001, 100)) return false;
    c.max_step_mm = static_cast<float>(d);
  } else if (k == "max_total_mm") {
    if (!num(0.01, 1000)) return false;
    c.max_total_mm = static_cast<float>(d);
  } else if (k == "torch_offset_mm") {
    if (!num(-100, 100)) return false;
    c.torch_offset_mm = static_cast<float>(d);
  } else if (k == "cross_offset_mm") {
    if (!num(-100, 100)) return false;
    c.cross_offset_mm = static_cast<float>(d);
  } else if (k == "ramp_mm") {
    if (!num(0.0001, 100)) return false;
    c.ramp_mm = static_cast<float>(d);
  } else if (k == "max_age_ms") {
    if (!num(0, 3600000)) return false;
    c.max_age_ms = static_cast<std::uint32_t>(d);
  } else if (k == "max_gap_mm") {
    if (!num(0.01, 1000)) return false;
    c.max_gap_mm = static_cast<float>(d);
  } else {
    return *err = "unknown key '" + k + "' (config, side, mode, gain, deadband_mm, max_step_mm, max_total_mm, "
                  "torch_offset_mm, cross_offset_mm, on_loss, ramp_mm, max_age_ms, lag, max_gap_mm)", false;
  }
  return true;
}

}  // namespace

bool parse_robot_spec(const std::string& s, RobotSpec* out, std::string* err) {
  RobotSpec r;
  r.text = s;
  std::string rest;
  if (s.rfind("rsi://", 0) == 0) {
    r.kind = RobotSpec::Kind::kRsi;
    r.cc.mode = robot::CorrMode::kRelative;
    r.cc.quantum_mm = 1e-4;  // the answer's 4 decimals
  } else if (s.rfind("egm://", 0) == 0) {
    r.kind = RobotSpec::Kind::kEgm;
    r.cc.mode = robot::CorrMode::kAbsolute;
  } else {
    return *err = "--robot '" + s + "': not rsi://ADDR:PORT[?...] or egm://ADDR:PORT[?...]", false;
  }
  rest = s.substr(6);
  const auto q = rest.find('?');
  const std::string hp = rest.substr(0, q);
  const auto colon = hp.rfind(':');
  if (colon == std::string::npos) return *err = "--robot '" + s + "': no :PORT", false;
  in_addr a{};
  if (inet_pton(AF_INET, hp.substr(0, colon).c_str(), &a) != 1)
    return *err = "--robot '" + s + "': '" + hp.substr(0, colon) + "' is not an IPv4 address", false;
  r.ip = ntohl(a.s_addr);
  double port = 0;
  if (!to_double(hp.substr(colon + 1), 0, 65535, &port) || port != std::floor(port))
    return *err = "--robot '" + s + "': bad port", false;
  r.port = static_cast<std::uint16_t>(port);
  if (q != std::string::npos) {
    std::string query = rest.substr(q + 1);
    std::size_t at = 0;
    while (at <= query.size()) {
      const auto amp = query.find('&', at);
      const std::string kv = query.substr(at, amp == std::string::npos ? std::string::npos : amp - at);
      const auto eq = kv.find('=');
      if (kv.empty() || eq == std::string::npos) return err->assign("--robot '").append(s).append("': '").append(kv).append("' is not key=value"), false;
      std::string why;
      if (!apply(&r, kv.substr(0, eq), kv.substr(eq + 1), &why)) return err->assign("--robot '").append(s).append("': ").append(why), false;
      if (amp == std::string::npos) break;
      at = amp + 1;
    }
  }
  *out = r;
  return true;
}

}  // namespace seamstream::drivers
