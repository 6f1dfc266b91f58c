// Binary PGM (P5) frames, 8- or 16-bit: camera frames of a line-laser profiler on disk
// (`seamstream sim --frames`, `laser-line`, `run --source frames:`).
#pragma once

#include <dirent.h>

#include <algorithm>
#include <cctype>
#include <cstdint>
#include <cstdlib>
#include <fstream>
#include <string>
#include <vector>

#include "cli_common.hpp"

namespace cli {

struct Pgm {
  std::uint32_t width = 0, height = 0;
  std::uint32_t maxval = 0;
  std::vector<std::uint8_t> data;  // 8-bit, or 16-bit little endian (PGM stores big endian)
};

// Binary PGM (P5), 8- or 16-bit; comments in the header allowed. Dies with the reason otherwise.
inline Pgm read_pgm(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) die(path + ": cannot open", 1);
  auto token = [&]() {
    std::string t;
    char ch;
    while (in.get(ch)) {
      if (ch == '#') {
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
  if (token() != "P5") die(path + ": not a binary PGM (P5)", 1);
  Pgm p;
  const std::string w = token(), h = token(), m = token();
  char* end = nullptr;
  p.width = static_cast<std::uint32_t>(std::strtoul(w.c_str(), &end, 10));
  p.height = static_cast<std::uint32_t>(std::strtoul(h.c_str(), &end, 10));
  p.maxval = static_cast<std::uint32_t>(std::strtoul(m.c_str(), &end, 10));
  if (p.width == 0 || p.height == 0 || p.width > 65536 || p.height > 65536 || p.maxval == 0 || p.maxval > 65535)
    die(path + ": the PGM header has no valid width, height or maxval", 1);
  const std::size_t bpp = p.maxval > 255 ? 2 : 1, n = std::size_t{p.width} * p.height * bpp;
  p.data.resize(n);
  if (!in.read(reinterpret_cast<char*>(p.data.data()), static_cast<std::streamsize>(n)))
    die(path + ": truncated: " + std::to_string(n) + " bytes of pixels expected", 1);
  if (bpp == 2)
    for (std::size_t i = 0; i < n; i += 2) std::swap(p.data[i], p.data[i + 1]);
  return p;
}

/// Writes 8-bit pixels (maxval 255) as a binary PGM; false on a write error.
inline bool write_pgm8(const std::string& path, std::uint32_t w, std::uint32_t h, const std::uint8_t* px) {
  std::ofstream o(path, std::ios::binary);
  o << "P5\n" << w << " " << h << "\n255\n";
  o.write(reinterpret_cast<const char*>(px), static_cast<std::streamsize>(std::size_t{w} * h));
  return static_cast<bool>(o);
}

/// The .pgm files of a directory, in name order (frame_00000.pgm, ...). Dies when it cannot be read.
inline std::vector<std::string> pgm_files(const std::string& dir) {
  std::vector<std::string> names;
  DIR* d = ::opendir(dir.c_str());
  if (d == nullptr) die(dir + ": cannot open the directory", 1);
  while (const dirent* e = ::readdir(d)) {
    const std::string n = e->d_name;
    if (n.size() > 4 && n.compare(n.size() - 4, 4, ".pgm") == 0) names.push_back(dir + "/" + n);
  }
  ::closedir(d);
  std::sort(names.begin(), names.end());
  return names;
}

}  // namespace cli
