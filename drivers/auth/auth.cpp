#include "seamstream/drivers/auth.hpp"

#include <sodium.h>

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cctype>
#include <charconv>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <iterator>
#include <vector>

namespace seamstream::drivers {

std::unique_ptr<Key> Key::from_bytes(const std::uint8_t* key32) {
  if (sodium_init() < 0) return nullptr;
  auto k = std::unique_ptr<Key>(new Key());
  std::memcpy(k->key_.data(), key32, 32);
  // Key check: 16 bits of a keyed BLAKE2b over a fixed label, so a receiver with another key can
  // say "wrong key" instead of "forged", without the MAC key itself leaving the box.
  std::uint8_t h[16];
  static const char kLabel[] = "seamstream key check v1";
  crypto_generichash(h, sizeof h, reinterpret_cast<const unsigned char*>(kLabel), sizeof kLabel - 1, k->key_.data(), 32);
  k->mac_.compute = &Key::compute;
  k->mac_.ctx = k.get();
  k->mac_.key_check = static_cast<std::uint16_t>(h[0] | (h[1] << 8));
  return k;
}

void Key::compute(void* ctx, const std::uint8_t* data, std::size_t len, std::uint64_t freshness,
                  std::uint8_t out[proto::frame::kMacBytes]) {
  const auto* k = static_cast<const Key*>(ctx);
  crypto_auth_hmacsha256_state st;
  crypto_auth_hmacsha256_init(&st, k->key_.data(), k->key_.size());
  crypto_auth_hmacsha256_update(&st, data, len);
  std::uint8_t fv[8];
  for (int i = 0; i < 8; ++i) fv[i] = static_cast<std::uint8_t>(freshness >> (8 * i));
  crypto_auth_hmacsha256_update(&st, fv, sizeof fv);
  std::uint8_t full[crypto_auth_hmacsha256_BYTES];
  crypto_auth_hmacsha256_final(&st, full);
  std::memcpy(out, full, proto::frame::kMacBytes);
  sodium_memzero(full, sizeof full);
}

void Key::state_mac(const std::string& text, std::uint8_t out[16]) const {
  // A subkey of its own (keyed BLAKE2b of a label under the link key), so the state's MAC and the
  // frames' never share a key.
  static const char kLabel[] = "seamstream state mac v2";
  std::uint8_t sub[32];
  crypto_generichash(sub, sizeof sub, reinterpret_cast<const unsigned char*>(kLabel), sizeof kLabel - 1, key_.data(), key_.size());
  crypto_generichash(out, 16, reinterpret_cast<const unsigned char*>(text.data()), text.size(), sub, sizeof sub);
  sodium_memzero(sub, sizeof sub);
}

bool Key::weak(const std::uint8_t* key32) {
  // Three signs of a key that was typed or counted rather than drawn (auth.hpp). For 32 random
  // bytes each is far out of reach: fewer than 10 distinct values or differences below 1e-20,
  // all printable (95/256)^32 = 1.6e-14.
  bool seen[256] = {}, step[256] = {};
  int distinct = 0, steps = 0;
  bool printable = true;
  for (int i = 0; i < 32; ++i) {
    if (!seen[key32[i]]) {
      seen[key32[i]] = true;
      ++distinct;
    }
    printable = printable && key32[i] >= 0x20 && key32[i] <= 0x7e;
    if (i > 0) {
      const auto d = static_cast<std::uint8_t>(key32[i] - key32[i - 1]);
      if (!step[d]) {
        step[d] = true;
        ++steps;
      }
    }
  }
  return distinct < 10 || steps < 10 || printable;
}

namespace {
std::string errno_text() { return std::strerror(errno); }

// Reads a small regular file that only its owner may touch; false with *err otherwise. Opened
// non-blocking, so a FIFO in its place is refused at once instead of waiting for a writer; a
// secret must have one name (a hard link elsewhere is a copy nobody guards); a state file must
// belong to the user reading it.
bool read_private(const std::string& path, const char* what, std::string* out, std::string* err, bool secret) {
  const int fd = ::open(path.c_str(), O_RDONLY | O_NOFOLLOW | O_CLOEXEC | O_NONBLOCK);
  if (fd < 0) {
    if (err) *err = path + ": cannot open the " + what + ": " + (errno == ELOOP ? "it is a symlink" : errno_text());
    return false;
  }
  struct stat st {};
  if (fstat(fd, &st) != 0 || !S_ISREG(st.st_mode)) {
    ::close(fd);
    if (err) *err = path + ": the " + what + " is not a regular file";
    return false;
  }
  if (secret && st.st_nlink != 1) {
    ::close(fd);
    if (err) *err = path + ": the " + what + " has " + std::to_string(st.st_nlink) + " hard links; a key must have one name (copy it)";
    return false;
  }
  if (!secret && st.st_uid != ::geteuid()) {
    ::close(fd);
    if (err) *err = path + ": the " + what + " belongs to user " + std::to_string(st.st_uid) + ", not to this user (" +
                    std::to_string(::geteuid()) + "): it is not this receiver's own";
    return false;
  }
  const mode_t open_to = secret ? (S_IRWXG | S_IRWXO) : (S_IWGRP | S_IWOTH);
  if ((st.st_mode & open_to) != 0) {
    ::close(fd);
    char mode[8];
    std::snprintf(mode, sizeof mode, "%04o", static_cast<unsigned>(st.st_mode & 07777));
    if (err) *err = path + ": the " + what + " has mode " + mode + ", open to group or others: chmod 600 " + path;
    return false;
  }
  if (st.st_size > 4096) {
    ::close(fd);
    if (err) *err = path + ": the " + what + " is " + std::to_string(st.st_size) + " bytes, too large";
    return false;
  }
  out->assign(static_cast<std::size_t>(st.st_size), '\0');
  const ssize_t got = ::read(fd, out->data(), out->size());
  ::close(fd);
  if (got != static_cast<ssize_t>(out->size())) {
    if (err) *err = path + ": cannot read the " + what;
    return false;
  }
  return true;
}

// Writes `text` to `path` through PATH.tmp.PID (O_EXCL | O_NOFOLLOW, mode 0600), fsync and rename;
// without `overwrite`, an existing path (a symlink included) is refused. Nothing is left behind on
// failure.
bool write_private(const std::string& path, const std::string& text, bool overwrite, std::string* err) {
  struct stat st {};
  if (!overwrite && lstat(path.c_str(), &st) == 0) {
    if (err) *err = path + ": exists; not overwritten (--force replaces it)";
    return false;
  }
  const std::string tmp = path + ".tmp." + std::to_string(::getpid());
  const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_NOFOLLOW | O_CLOEXEC, 0600);
  if (fd < 0) {
    if (err) *err = tmp + ": cannot create: " + errno_text();
    return false;
  }
  std::size_t done = 0;
  bool ok = true;
  while (ok && done < text.size()) {
    const ssize_t w = ::write(fd, text.data() + done, text.size() - done);
    if (w <= 0) ok = false;
    else done += static_cast<std::size_t>(w);
  }
  const std::string why = ok ? std::string() : errno_text();
  ok = ok && ::fsync(fd) == 0;
  const std::string why_sync = ok || !why.empty() ? why : errno_text();
  ok = (::close(fd) == 0) && ok;
  if (ok && !overwrite && ::link(tmp.c_str(), path.c_str()) != 0) {
    // link() fails on an existing name, so a file created meanwhile is not replaced either.
    if (err) *err = path + ": " + (errno == EEXIST ? std::string("exists; not overwritten (--force replaces it)") : errno_text());
    ::unlink(tmp.c_str());
    return false;
  }
  if (ok && overwrite && ::rename(tmp.c_str(), path.c_str()) != 0) {
    if (err) *err = path + ": cannot replace: " + errno_text();
    ::unlink(tmp.c_str());
    return false;
  }
  if (!ok) {
    if (err) *err = path + ": cannot write: " + (why_sync.empty() ? std::string("I/O error") : why_sync);
    ::unlink(tmp.c_str());
    return false;
  }
  if (!overwrite) ::unlink(tmp.c_str());
  // The directory entry too, so the new name survives a power cut.
  const auto slash = path.rfind('/');
  const std::string dir = slash == std::string::npos ? "." : (slash == 0 ? "/" : path.substr(0, slash));
  const int dfd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (dfd >= 0) {
    (void)::fsync(dfd);
    ::close(dfd);
  }
  return true;
}
}  // namespace

std::unique_ptr<Key> Key::load(const std::string& path, std::string* err) {
  std::string s;
  if (!read_private(path, "key file", &s, err, true)) return nullptr;
  std::vector<std::uint8_t> key;
  if (s.size() == 32) {
    key.assign(s.begin(), s.end());
  } else {
    std::string hex;
    for (char c : s)
      if (!std::isspace(static_cast<unsigned char>(c))) hex += c;
    if (hex.size() != 64) {
      if (err) *err = path + ": a key is 32 bytes, raw or as 64 hex digits (this file has " + std::to_string(s.size()) + " bytes)";
      return nullptr;
    }
    key.resize(32);
    std::size_t bin_len = 0;
    if (sodium_hex2bin(key.data(), key.size(), hex.c_str(), hex.size(), nullptr, &bin_len, nullptr) != 0 || bin_len != 32) {
      if (err) *err = path + ": the key is not valid hex";
      return nullptr;
    }
  }
  sodium_memzero(s.data(), s.size());
  if (weak(key.data())) {
    sodium_memzero(key.data(), key.size());
    if (err) *err = path + ": a weak key (fewer than 10 distinct byte values): make one with 'seamstream keygen'";
    return nullptr;
  }
  auto k = from_bytes(key.data());
  sodium_memzero(key.data(), key.size());
  if (!k && err) *err = "libsodium failed to initialise";
  return k;
}

bool Key::generate(const std::string& path, bool overwrite, std::string* err) {
  if (sodium_init() < 0) {
    if (err) *err = "libsodium failed to initialise";
    return false;
  }
  std::uint8_t key[32];
  do randombytes_buf(key, sizeof key);
  while (weak(key));
  char hex[65];
  sodium_bin2hex(hex, sizeof hex, key, sizeof key);
  sodium_memzero(key, sizeof key);
  std::string text = std::string(hex) + "\n";
  sodium_memzero(hex, sizeof hex);
  const bool ok = write_private(path, text, overwrite, err);
  sodium_memzero(text.data(), text.size());
  return ok;
}

namespace {

// The value field: decimal digits only (no sign, no space, no leading zero), within 64 bits, and
// leaving the sender a scan id to go on with (a high half of 2^32 - 1 would refuse every frame).
bool parse_value(const std::string& s, std::size_t* at, std::uint64_t* v) {
  std::size_t e = *at;
  while (e < s.size() && s[e] >= '0' && s[e] <= '9') ++e;
  if (e == *at || e - *at > 20 || (s[*at] == '0' && e - *at > 1)) return false;
  const auto r = std::from_chars(s.data() + *at, s.data() + e, *v);
  if (r.ec != std::errc() || r.ptr != s.data() + e || (*v >> 32) >= 0xFFFFFFFFull) return false;
  *at = e;
  return true;
}

std::string hex16(const std::uint8_t* b) {
  char h[33];
  sodium_bin2hex(h, sizeof h, b, 16);
  return h;
}

// The state file's directory exists, and nobody but its owner (this user or root) can replace
// names in it (a sticky directory, /tmp, is safe: others cannot rename over our file).
bool state_dir_ok(const std::string& path, std::string* err) {
  const auto slash = path.rfind('/');
  const std::string dir = slash == std::string::npos ? "." : (slash == 0 ? "/" : path.substr(0, slash));
  struct stat st {};
  if (::stat(dir.c_str(), &st) != 0 || !S_ISDIR(st.st_mode)) {
    if (err) *err = path + ": the freshness state's directory " + dir + " does not exist";
    return false;
  }
  const bool others_write = (st.st_mode & (S_IWGRP | S_IWOTH)) != 0 && (st.st_mode & S_ISVTX) == 0;
  if (others_write || (st.st_uid != ::geteuid() && st.st_uid != 0)) {
    if (err) *err = path + ": the freshness state's directory " + dir + " can be changed by another user; keep the state where only this user writes";
    return false;
  }
  return true;
}

constexpr char kV1[] = "seamstream freshness v1 ";
constexpr char kV2[] = "seamstream freshness v2 ";

}  // namespace

bool FreshnessFile::read(const std::string& path, std::uint64_t* value, std::string* err, const Key* mac_key) {
  *value = 0;
  if (!state_dir_ok(path, err)) return false;
  struct stat st {};
  if (lstat(path.c_str(), &st) != 0 && errno == ENOENT) return true;
  std::string s;
  if (!read_private(path, "freshness state", &s, err, false)) return false;
  const std::string& head = mac_key ? kV2 : kV1;
  std::size_t at = head.size();
  std::uint64_t v = 0;
  bool ok = s.compare(0, head.size(), head) == 0 && parse_value(s, &at, &v);
  if (ok && mac_key) {
    std::uint8_t mac[16];
    mac_key->state_mac(s.substr(0, at), mac);
    ok = s.size() > at && s[at] == ' ' && s.compare(at + 1, 32, hex16(mac)) == 0 && (at += 33, true);
    if (!ok && err) {
      *err = path + ": the freshness state does not match this link key (tampered with, or another link's)";
      return false;
    }
  }
  ok = ok && s.size() == at + 1 && s[at] == '\n';
  if (!ok) {
    if (err) *err = path + ": not a seamstream freshness state (" + (mac_key ? "v2: digits, then its MAC" : "v1: digits") +
                    "); delete it only if both ends are re-keyed";
    return false;
  }
  *value = v;
  return true;
}

bool FreshnessFile::write(const std::string& path, std::uint64_t value, std::string* err, const Key* mac_key) {
  if (!mac_key) return write_private(path, kV1 + std::to_string(value) + "\n", true, err);
  const std::string text = kV2 + std::to_string(value);
  std::uint8_t mac[16];
  mac_key->state_mac(text, mac);
  return write_private(path, text + " " + hex16(mac) + "\n", true, err);
}

}  // namespace seamstream::drivers
