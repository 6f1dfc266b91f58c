// Pre-shared keys for the robot link, with libsodium's HMAC-SHA-256 truncated to 8 bytes as the
// SecOC-style MAC of proto/frame.hpp.
#pragma once

#include <array>
#include <cstdint>
#include <memory>
#include <string>

#include "seamstream/proto/frame.hpp"

namespace seamstream::drivers {

class Key {
 public:
  /// A key file holds 32 bytes: raw, or as 64 hex digits (whitespace ignored). Null with *err set.
  static std::unique_ptr<Key> load(const std::string& path, std::string* err);
  static std::unique_ptr<Key> from_bytes(const std::uint8_t* key32);
  /// Writes a fresh random key as hex (for `seamstream keygen`).
  static bool generate(const std::string& path, std::string* err);

  const proto::frame::Mac& mac() const { return mac_; }

 private:
  Key() = default;
  static void compute(void* ctx, const std::uint8_t* data, std::size_t len, std::uint64_t freshness,
                      std::uint8_t out[proto::frame::kMacBytes]);
  std::array<std::uint8_t, 32> key_{};
  proto::frame::Mac mac_{};
};

}  // namespace seamstream::drivers
