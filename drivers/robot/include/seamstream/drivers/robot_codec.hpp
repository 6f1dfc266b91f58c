// The robot interfaces' wire formats: KUKA RSI (XML) and ABB EGM (protobuf path correction), parsed
// and written without allocation once set up (docs/robot_interfaces.md). Numbers in, numbers out: the
// correction itself is lib/'s (seamstream/robot/correction.hpp).
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

namespace seamstream::drivers {

/// Largest robot datagram parsed; longer ones are refused (counted as oversize) before parsing.
inline constexpr std::size_t kRobotMaxDatagram = 8192;

/// Why a datagram from the robot was not answered.
enum class RobotBad : std::uint8_t {
  kNone = 0,
  kOversize,      ///< over kRobotMaxDatagram (or cut by the socket)
  kEmpty,         ///< zero bytes
  kXml,           ///< RSI: not well-formed XML (truncated, random bytes)
  kRoot,          ///< RSI: the root is not <Rob>
  kNoIpoc,        ///< RSI: no <IPOC>, or not a number
  kNoPose,        ///< RSI: no actual pose element (RIst) or a coordinate that is not a finite number; EGM: no feedBack.cartesian.pos
  kProtobuf,      ///< EGM: not an EgmRobot (the parse failed)
  kNoHeader,      ///< EGM: no header, or an mtype other than DATA
  kCount
};
const char* robot_bad_name(RobotBad b) noexcept;

/// What the integrator's RSI ETHERNET configuration (its XML file) names.
struct RsiConfig {
  std::string sen_type = "ImFree";     ///< CONFIG/SENTYPE: the answer's <Sen Type>
  std::string corr_element = "RKorr";  ///< RECEIVE ELEMENT TAG="RKorr.X" ...: the correction's element
  std::vector<std::string> corr_attrs = {"X", "Y", "Z", "A", "B", "C"};  ///< its attributes, in the file's order
  std::string actual = "RIst";         ///< SEND ELEMENT TAG="DEF_RIst": the actual TCP pose
};
/// Reads CONFIG/SENTYPE and the RECEIVE elements (all of one element, with X, Y and Z among them);
/// false with *err naming what is wrong. Start-up only (it allocates).
bool load_rsi_config(const std::string& path, RsiConfig* cfg, std::string* err);

struct RsiIn {
  std::uint64_t ipoc = 0;
  double tcp_mm[3] = {0, 0, 0};
};

/// KUKA RSI: pugixml's load_buffer_inplace over a fixed pool (no heap). The buffer is parsed in place.
class RsiCodec {
 public:
  explicit RsiCodec(RsiConfig cfg);
  ~RsiCodec();
  RsiCodec(const RsiCodec&) = delete;
  RsiCodec& operator=(const RsiCodec&) = delete;
  /// A <Rob> datagram: the IPOC and the actual TCP position. buf is modified.
  RobotBad parse(char* buf, std::size_t n, RsiIn* out) noexcept;
  /// The answer <Sen Type=..><corr X Y Z A B C/><IPOC>ipoc</IPOC></Sen>, X Y Z the correction (mm, 4
  /// decimals), the other attributes 0; its length, 0 when cap is too small.
  std::size_t answer(const double corr_mm[3], std::uint64_t ipoc, char* out, std::size_t cap) const noexcept;
  const RsiConfig& config() const noexcept { return cfg_; }
  /// Pool allocations refused (a document larger than the pool): counted as kXml too.
  static std::uint64_t pool_failures() noexcept;

 private:
  struct Impl;
  RsiConfig cfg_;
  std::unique_ptr<Impl> impl_;
};

struct EgmIn {
  std::uint32_t seqno = 0, tm = 0;
  double tcp_mm[3] = {0, 0, 0};
  double tool_z[3] = {0, 0, 1};  ///< the tool's z axis (from feedBack.cartesian.orient), base frame
  bool have_orient = false;
};

/// ABB EGM: one reused EgmRobot and EgmSensorPathCorr (libprotobuf, lite runtime), warmed up at
/// construction so that parsing any datagram up to kRobotMaxDatagram allocates nothing.
class EgmCodec {
 public:
  EgmCodec();
  ~EgmCodec();
  EgmCodec(const EgmCodec&) = delete;
  EgmCodec& operator=(const EgmCodec&) = delete;
  RobotBad parse(const std::uint8_t* buf, std::size_t n, EgmIn* out) noexcept;
  /// EgmSensorPathCorr {header {seqno, tm, PATH_CORRECTION}, pathCorr {pos (0, y, z), age}}; its
  /// length, 0 when cap is too small.
  std::size_t answer(std::uint32_t seqno, std::uint32_t tm_ms, double y_mm, double z_mm, std::uint32_t age_ms,
                     std::uint8_t* out, std::size_t cap) noexcept;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace seamstream::drivers
