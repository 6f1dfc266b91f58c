#include "seamstream/drivers/auth.hpp"

#include <sodium.h>

#include <cctype>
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

std::unique_ptr<Key> Key::load(const std::string& path, std::string* err) {
  std::ifstream f(path, std::ios::binary);
  if (!f) {
    if (err) *err = path + ": cannot open the key file";
    return nullptr;
  }
  const std::string s((std::istreambuf_iterator<char>(f)), {});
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
  auto k = from_bytes(key.data());
  sodium_memzero(key.data(), key.size());
  if (!k && err) *err = "libsodium failed to initialise";
  return k;
}

bool Key::generate(const std::string& path, std::string* err) {
  if (sodium_init() < 0) return false;
  std::uint8_t key[32];
  randombytes_buf(key, sizeof key);
  char hex[65];
  sodium_bin2hex(hex, sizeof hex, key, sizeof key);
  sodium_memzero(key, sizeof key);
  std::FILE* f = std::fopen(path.c_str(), "w");
  if (!f) {
    if (err) *err = path + ": cannot create";
    return false;
  }
  std::fprintf(f, "%s\n", hex);
  sodium_memzero(hex, sizeof hex);
  return std::fclose(f) == 0;
}

}  // namespace seamstream::drivers
