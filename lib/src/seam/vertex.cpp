#include "seamstream/seam/vertex.hpp"

#include <cstring>

namespace seamstream::seam {

const char* seam_event_names(std::uint8_t events, char* buf, std::size_t n) noexcept {
  if (buf == nullptr || n == 0) return "";
  buf[0] = '\0';
  static constexpr struct {
    std::uint8_t bit;
    const char* name;
  } kNames[] = {{kSeamStart, "start"}, {kSeamEnd, "end"}, {kSeamTack, "tack"}, {kSeamGap, "gap"}, {kSeamLost, "lost"}};
  std::size_t at = 0;
  for (const auto& e : kNames) {
    if ((events & e.bit) == 0) continue;
    const std::size_t len = std::strlen(e.name) + (at != 0 ? 1 : 0);
    if (at + len >= n) break;
    if (at != 0) buf[at++] = '+';
    std::memcpy(buf + at, e.name, std::strlen(e.name) + 1);
    at += std::strlen(e.name);
  }
  return buf;
}

}  // namespace seamstream::seam
