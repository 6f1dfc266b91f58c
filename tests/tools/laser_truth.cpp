// laser_truth DIR [--method cog|br4|gauss] [--min-peak DN] [--k-sigma K] [--max-err PX] [--min-share S]
// Runs the laser-line extractor over a directory written by render_frames (frame_*.pgm in name order,
// truth.csv) and judges every column against the renderer's truth:
//   * every column returned valid must have a truth row within --max-err px (default 0.5) of the
//     returned row, whatever the truth's reason (ok, faded, shadow, occluded, off_image); a valid
//     column where the truth has no row ("none") is a gross point;
//   * of the truth-valid ("ok") columns, at least --min-share (default 0) must be returned valid;
//   * columns flagged as a double stripe are counted apart (at most 0.5% of the valid ones).
// Prints one line of figures (worst error and where, shares, counts by reason); exit 1 when a rule
// fails, 2 on bad input. Shares no code with render_frames; the extractor is the library's.
#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <dirent.h>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include "seamstream/core/arena.hpp"
#include "seamstream/optics/laser_line.hpp"

namespace op = seamstream::optics;

namespace {
struct Truth {
  bool valid = false, has_row = false;
  double row = 0.0;
  std::string reason;
};

[[noreturn]] void fail(const std::string& m) {
  std::fprintf(stderr, "laser_truth: %s\n", m.c_str());
  std::exit(2);
}

struct Pgm {
  std::uint32_t w = 0, h = 0, maxval = 0;
  std::vector<std::uint8_t> px;  // 8-bit as is, 16-bit as little-endian pairs (the extractor's layout)
};

Pgm read_pgm(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  std::string magic;
  Pgm p;
  f >> magic >> p.w >> p.h >> p.maxval;
  if (!f || magic != "P5" || p.w == 0 || p.h == 0 || p.maxval == 0 || p.maxval > 65535) fail(path + ": not a binary PGM");
  f.get();
  const std::size_t bpp = p.maxval > 255 ? 2 : 1, n = std::size_t{p.w} * p.h * bpp;
  p.px.resize(n);
  f.read(reinterpret_cast<char*>(p.px.data()), static_cast<std::streamsize>(n));
  if (!f) fail(path + ": short pixel data");
  if (bpp == 2)
    for (std::size_t i = 0; i < n; i += 2) std::swap(p.px[i], p.px[i + 1]);  // PGM is big-endian
  return p;
}

std::map<std::pair<int, int>, Truth> read_truth(const std::string& path) {
  std::ifstream f(path);
  if (!f) fail(path + ": cannot open");
  std::string line;
  std::getline(f, line);
  std::map<std::pair<int, int>, Truth> t;
  while (std::getline(f, line)) {
    std::stringstream ss(line);
    std::string cell[8];
    for (auto& c : cell) std::getline(ss, c, ',');
    Truth x;
    x.valid = cell[2] == "1";
    x.has_row = cell[3] != "nan" && !cell[3].empty();
    x.row = x.has_row ? std::strtod(cell[3].c_str(), nullptr) : 0.0;
    x.reason = cell[7];
    t[{std::atoi(cell[0].c_str()), std::atoi(cell[1].c_str())}] = x;
  }
  return t;
}

// An option's value: the whole string a number, or exit 2 naming it.
double number(const std::string& opt, const std::string& v) {
  char* end = nullptr;
  errno = 0;
  const double x = std::strtod(v.c_str(), &end);
  if (v.empty() || end != v.c_str() + v.size() || errno != 0 || !std::isfinite(x)) fail(opt + " " + v + ": not a number");
  return x;
}

std::vector<std::string> frames_in(const std::string& dir) {
  std::vector<std::string> v;
  DIR* d = opendir(dir.c_str());
  if (d == nullptr) fail(dir + ": cannot open");
  while (dirent* e = readdir(d)) {
    const std::string n = e->d_name;
    if (n.size() > 4 && n.rfind("frame_", 0) == 0 && n.substr(n.size() - 4) == ".pgm") v.push_back(dir + "/" + n);
  }
  closedir(d);
  std::sort(v.begin(), v.end());
  return v;
}
}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) fail("usage: laser_truth DIR [--method M] [--min-peak DN] [--k-sigma K] [--max-err PX] [--min-share S]");
  const std::string dir = argv[1];
  std::string method = "cog";
  double max_err = 0.5, min_share = 0.0, k_sigma = -1.0;
  long min_peak = -1;
  for (int i = 2; i < argc; i += 2) {
    const std::string k = argv[i];
    if (i + 1 >= argc) fail("option " + k + " has no value");
    const std::string v = argv[i + 1];
    if (k == "--method") method = v;
    else if (k == "--min-peak") {
      const double mp = number(k, v);
      if (mp != std::floor(mp) || mp < 0 || mp > 65535) fail(k + " " + v + ": not a count of DN 0..65535");
      min_peak = static_cast<long>(mp);
    }
    else if (k == "--k-sigma") k_sigma = number(k, v);
    else if (k == "--max-err") max_err = number(k, v);
    else if (k == "--min-share") min_share = number(k, v);
    else fail("unknown option " + k);
  }
  const auto truth = read_truth(dir + "/truth.csv");
  const auto files = frames_in(dir);
  if (files.empty()) fail(dir + ": no frame_*.pgm");
  double worst = 0.0;
  std::string worst_at = "-";
  long doubles = 0, truth_valid = 0, found_of_valid = 0, returned = 0, bad = 0, gross = 0;
  std::map<std::string, long> valid_by_reason;
  for (std::size_t fi = 0; fi < files.size(); ++fi) {
    const Pgm p = read_pgm(files[fi]);
    op::LineConfig cfg = op::line_config_for(p.maxval);
    if (!op::parse_method(method.c_str(), &cfg.method)) fail("bad --method " + method);
    if (min_peak >= 0) cfg.min_peak = static_cast<std::uint16_t>(min_peak);
    if (k_sigma >= 0) cfg.k_sigma = static_cast<float>(k_sigma);
    std::vector<unsigned char> mem(op::LineExtractor::required_bytes(p.w) + 16);
    op::LineExtractor* x = op::LineExtractor::create(p.w, seamstream::align_up(mem.data(), 16), mem.size() - 16);
    const std::uint8_t bpp = p.maxval > 255 ? 2 : 1;
    const op::Image img{p.px.data(), p.w, p.h, std::size_t{p.w} * bpp, bpp, 1};
    std::vector<op::LinePoint> out(p.w);
    if (x == nullptr || !x->extract(img, cfg, out.data())) fail(files[fi] + ": extraction refused the frame");
    for (std::uint32_t c = 0; c < p.w; ++c) {
      const auto it = truth.find({static_cast<int>(fi), static_cast<int>(c)});
      if (it == truth.end()) fail("truth.csv has no row for frame " + std::to_string(fi) + " column " + std::to_string(c));
      const Truth& t = it->second;
      if (t.valid) ++truth_valid;
      if (t.valid && out[c].valid) ++found_of_valid;
      if (!out[c].valid) continue;
      ++returned;
      ++valid_by_reason[t.reason];
      // A flagged double stripe: two lit surface points in one column (an occlusion edge); the
      // extractor keeps the stronger, the truth the one nearest the camera. Counted apart.
      if ((out[c].flags & op::kLineDoublePeak) != 0) {
        ++doubles;
        continue;
      }
      const double err = t.has_row ? std::fabs(static_cast<double>(out[c].row) - t.row) : INFINITY;
      if (!t.has_row) ++gross;
      if (err > max_err) {
        ++bad;
        if (std::getenv("LASER_TRUTH_DUMP") != nullptr)
          std::printf("  frame %zu col %u: row %.3f truth %.3f (%s) peak %u bg %u width %u flags %u\n", fi, c,
                      static_cast<double>(out[c].row), t.row, t.reason.c_str(), out[c].peak, out[c].background, out[c].width,
                      out[c].flags);
      }
      if (err > worst || (std::isinf(err) && !std::isinf(worst))) {
        worst = err;
        worst_at = "frame " + std::to_string(fi) + " col " + std::to_string(c) + " (" + t.reason + ")";
      }
    }
  }
  const double share = truth_valid ? static_cast<double>(found_of_valid) / static_cast<double>(truth_valid) : 0.0;
  std::printf("%s: %s frames %zu, truth-valid %ld, of them returned valid %ld (%.2f%%), returned valid %ld [", dir.c_str(),
              method.c_str(), files.size(), truth_valid, found_of_valid, 100.0 * share, returned);
  for (const auto& [r, n] : valid_by_reason) std::printf(" %s %ld", r.c_str(), n);
  std::printf(" ], worst valid-row error %.4f px at %s, over %.2f px %ld, no truth row %ld, flagged double stripes %ld\n", worst,
              worst_at.c_str(), max_err, bad, gross, doubles);
  // A set with no truth-valid column, or from which nothing came back, proves nothing: a failure.
  const char* why = truth_valid == 0 ? "the truth has no valid column (nothing to judge)"
                    : returned == 0  ? "the extractor returned no valid column"
                    : bad != 0       ? "valid rows beyond the error bound"
                    : share < min_share ? "too few truth-valid columns returned valid"
                    : doubles * 200 > returned ? "too many double stripes"  // doubles: at most 0.5%
                                               : nullptr;
  const bool ok = why == nullptr;
  if (!ok) std::printf("FAIL: %s\n", why);
  return ok ? 0 : 1;
}
