// Binary PGM frames. See pgm_io.hpp.
#include "seamstream/drivers/pgm_io.hpp"

#include <cctype>
#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <utility>

namespace seamstream::drivers {

bool read_pgm(const std::string& path, Pgm* out, std::string* err) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return *err = path + ": cannot open", false;
  auto token = [&]() {
    std::string t;
    char ch;
    while (in.get(ch)) {
      if (ch == '#' && t.empty()) {
        std::string skip;
        std::getline(in, skip);
      } else if (std::isspace(static_cast<unsigned char>(ch))) {
        if (!t.empty()) break;
      } else {
        t += ch;
      }
    }
    return t;
  };
  if (token() != "P5") return *err = path + ": not a binary PGM (P5)", false;
  const std::string w = token(), h = token(), m = token();
  auto number = [](const std::string& s) -> unsigned long {
    if (s.empty() || !std::isdigit(static_cast<unsigned char>(s[0]))) return 0;
    char* end = nullptr;
    const unsigned long v = std::strtoul(s.c_str(), &end, 10);
    return *end == '\0' ? v : 0;
  };
  Pgm p;
  const unsigned long wv = number(w), hv = number(h), mv = number(m);
  if (wv == 0 || hv == 0 || wv > 65536 || hv > 65536 || mv == 0 || mv > 65535)
    return *err = path + ": the PGM header has no valid width, height or maxval", false;
  p.width = static_cast<std::uint32_t>(wv);
  p.height = static_cast<std::uint32_t>(hv);
  p.maxval = static_cast<std::uint32_t>(mv);
  const std::size_t bpp = p.bytes_per_pixel(), n = std::size_t{p.width} * p.height * bpp;
  p.data.resize(n);
  if (!in.read(reinterpret_cast<char*>(p.data.data()), static_cast<std::streamsize>(n)))
    return *err = path + ": truncated: " + std::to_string(n) + " bytes of pixels expected", false;
  if (bpp == 2)
    for (std::size_t i = 0; i < n; i += 2) std::swap(p.data[i], p.data[i + 1]);
  *out = std::move(p);
  return true;
}

bool write_pgm(const std::string& path, std::uint32_t width, std::uint32_t height, std::uint32_t maxval,
               const std::uint8_t* pixels, std::string* err) {
  const std::string tmp = path + ".tmp";
  {
    std::ofstream o(tmp, std::ios::binary);
    o << "P5\n" << width << " " << height << "\n" << maxval << "\n";
    const std::size_t n = std::size_t{width} * height;
    if (maxval <= 255) {
      o.write(reinterpret_cast<const char*>(pixels), static_cast<std::streamsize>(n));
    } else {
      std::vector<std::uint8_t> be(2 * n);
      for (std::size_t i = 0; i < n; ++i) {
        be[2 * i] = pixels[2 * i + 1];
        be[2 * i + 1] = pixels[2 * i];
      }
      o.write(reinterpret_cast<const char*>(be.data()), static_cast<std::streamsize>(be.size()));
    }
    o.flush();
    if (!o) {
      std::remove(tmp.c_str());
      return *err = path + ": write failed", false;
    }
  }
  if (std::rename(tmp.c_str(), path.c_str()) != 0) {
    const int e = errno;
    std::remove(tmp.c_str());
    return *err = path + ": " + std::strerror(e), false;
  }
  return true;
}

}  // namespace seamstream::drivers
