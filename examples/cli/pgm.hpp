// The CLI's side of drivers/pgm_io.hpp: reading dies with the reason; a directory's frames.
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
#include "seamstream/drivers/pgm_io.hpp"

namespace cli {

using Pgm = ss::drivers::Pgm;

// The frame, or die with the reason (exit 1).
inline Pgm read_pgm(const std::string& path) {
  Pgm p;
  std::string err;
  if (!ss::drivers::read_pgm(path, &p, &err)) die(err, 1);
  return p;
}

/// Writes 8-bit pixels (maxval 255) as a binary PGM; false on a write error.
inline bool write_pgm8(const std::string& path, std::uint32_t w, std::uint32_t h, const std::uint8_t* px) {
  std::string err;
  return ss::drivers::write_pgm(path, w, h, 255, px, &err);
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
