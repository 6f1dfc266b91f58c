// Pre-shared keys for the robot link, with libsodium's HMAC-SHA-256 truncated to 8 bytes as the
// SecOC-style MAC of proto/out/frame.hpp.
#pragma once

#include <array>
#include <cstdint>
#include <memory>
#include <string>

#include "seamstream/proto/out/frame.hpp"

namespace seamstream::drivers {

class Key {
 public:
  /// A key file holds 32 bytes: raw, or as 64 hex digits (whitespace ignored). Refused, null with
  /// *err set: a file group or others may read or write (chmod 600 it), a symlink, a file with
  /// more than one hard link, anything but a regular file (a FIFO is refused at once, never waited
  /// on), and a weak key (weak()).
  static std::unique_ptr<Key> load(const std::string& path, std::string* err);
  static std::unique_ptr<Key> from_bytes(const std::uint8_t* key32);
  /// True when the 32 bytes were typed or counted, not drawn: fewer than 10 distinct byte values
  /// (all zero, a repeated pattern), fewer than 10 distinct steps between neighbours mod 256 (00 01
  /// .. 1f, any stride, a repeated run), or every byte printable ASCII 0x20..0x7e (a phrase). A
  /// random key has about 25 distinct values and 29 distinct steps, and is all printable once in
  /// 6 x 10^13.
  static bool weak(const std::uint8_t* key32);
  /// Writes a fresh random key as hex (for `seamstream keygen`), mode 0600. An existing file (or a
  /// symlink) is refused unless `overwrite`, and then replaced by a rename, never written through.
  /// A failed write (a full disk) leaves no file and says why.
  static bool generate(const std::string& path, bool overwrite, std::string* err);

  const proto::frame::Mac& mac() const { return mac_; }
  /// 16 bytes of keyed BLAKE2b over `text`, under a subkey derived from this key for the state
  /// files (FreshnessFile), so a state cannot be planted or edited without the link key.
  void state_mac(const std::string& text, std::uint8_t out[16]) const;

 private:
  Key() = default;
  static void compute(void* ctx, const std::uint8_t* data, std::size_t len, std::uint64_t freshness,
                      std::uint8_t out[proto::frame::kMacBytes]);
  std::array<std::uint8_t, 32> key_{};
  proto::frame::Mac mac_{};
};

/// Persisted freshness for the robot link (SecOC's "freshness value manager"), in a small text
/// file beside the key: the sender keeps its start counter (the scan id, raised at each start
/// before any frame goes), the receiver the last freshness value it accepted. Written through a
/// temporary file, fsync and rename, so a crash leaves the old value or the new, never a torn one.
class FreshnessFile {
 public:
  /// Reads `path`: 0 when it does not exist; false with *err when it is unreadable, malformed,
  /// not owned by this user, writable by group or others, in a directory that is missing or that
  /// another user may change, or (with `mac_key`) when its MAC does not verify. The value is
  /// decimal digits only, within 64 bits, its high half (the scan id) below 2^32 - 1. With a key
  /// the file reads "seamstream freshness v2 VALUE MAC" (MAC: 32 hex digits, Key::state_mac of
  /// the text before it); without, "seamstream freshness v1 VALUE". One line, nothing after it.
  static bool read(const std::string& path, std::uint64_t* value, std::string* err, const Key* mac_key = nullptr);
  /// Replaces `path` with `value` atomically (mode 0600), v2 with its MAC when `mac_key` is given.
  /// False with *err (the disk is full, ...).
  static bool write(const std::string& path, std::uint64_t value, std::string* err, const Key* mac_key = nullptr);
  /// Where a key's state lives by default: KEY.tx-state (sender) or KEY.rx-state (receiver).
  static std::string beside(const std::string& key_path, bool sender) {
    return key_path + (sender ? ".tx-state" : ".rx-state");
  }
};

}  // namespace seamstream::drivers
