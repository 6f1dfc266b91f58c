// seamstream laser-line FRAME.pgm: the laser stripe's sub-pixel row in every column of one camera
// frame (lib/include/seamstream/optics/laser_line.hpp), as CSV; --stats times --repeat extractions.
#include <fstream>

#include "cli_common.hpp"
#include "pgm.hpp"
#include "seamstream/drivers/frame_profiler.hpp"
#include "seamstream/optics/laser_line.hpp"

namespace cli {
namespace {
namespace op = seamstream::optics;

struct LineOptions {
  std::string frame, out, method = "cog";
  std::uint32_t min_peak = 0, repeat = 1;
  float k_sigma = -1.0f, threshold = -1.0f;
  bool stats = false;
};

int laser_line(const LineOptions& o) {
  const Pgm pgm = read_pgm(o.frame);
  seamstream::drivers::LineChoice ch;  // the same choices as run --source frames:DIR?method=..
  if (!op::parse_method(o.method.c_str(), &ch.method)) die("--method: '" + o.method + "' is not cog, br4 or gauss");
  ch.min_peak = o.min_peak;
  ch.k_sigma = o.k_sigma;
  ch.cog_threshold = o.threshold;
  const op::LineConfig cfg = seamstream::drivers::line_config(ch, pgm.maxval);
  std::vector<unsigned char> mem(op::LineExtractor::required_bytes(pgm.width) + 16);
  op::LineExtractor* x = op::LineExtractor::create(pgm.width, ss::align_up(mem.data(), 16), mem.size() - 16);
  if (x == nullptr) die("internal error: no line extractor", 3);
  const std::uint8_t bpp = pgm.maxval > 255 ? 2 : 1;
  const op::Image img{pgm.data.data(), pgm.width, pgm.height, std::size_t{pgm.width} * bpp, bpp, 1};
  std::vector<op::LinePoint> line(pgm.width);
  const auto t0 = Clock::now();
  for (std::uint32_t k = 0; k < o.repeat; ++k)
    if (!x->extract(img, cfg, line.data())) die(o.frame + ": the frame could not be read as an image", 1);
  const double seconds = std::chrono::duration<double>(Clock::now() - t0).count();
  std::FILE* f = o.out.empty() ? stdout : std::fopen(o.out.c_str(), "w");
  if (f == nullptr) die(o.out + ": cannot create", 1);
  std::fprintf(f, "col,row,peak,width,valid,flags\n");
  for (std::uint32_t c = 0; c < pgm.width; ++c)
    std::fprintf(f, "%u,%.4f,%u,%u,%u,%u\n", c, static_cast<double>(line[c].row), line[c].peak, line[c].width, line[c].valid,
                 line[c].flags);
  if (f != stdout && std::fclose(f) != 0) die(o.out + ": write failed", 1);
  if (o.stats) {
    std::uint64_t valid = 0, weak = 0, low = 0;
    for (const auto& p : line) {
      valid += p.valid;
      weak += (p.flags & op::kLineTooWeak) != 0;
      low += (p.flags & op::kLineLowContrast) != 0;
    }
    const nlohmann::json j = {{"columns", pgm.width}, {"rows", pgm.height}, {"valid", valid}, {"too_weak", weak},
                              {"low_contrast", low}, {"method", o.method},
                              {"repeat", o.repeat}, {"seconds", seconds},
                              {"mpix_per_s", seconds > 0 ? static_cast<double>(pgm.width) * pgm.height * o.repeat / seconds / 1e6 : 0.0}};
    std::fprintf(o.out.empty() ? stderr : stdout, "%s\n", j.dump().c_str());
  }
  return 0;
}
}  // namespace

Command add_laser_line(CLI::App& app) {
  auto o = std::make_shared<LineOptions>();
  CLI::App* c = app.add_subcommand("laser-line", "the laser stripe's sub-pixel row per column of a camera frame (PGM), as CSV");
  c->add_option("FRAME", o->frame, "8- or 16-bit binary PGM")->required();
  c->add_option("--method", o->method, "centre of gravity, Blais-Rioux 4th order, or 3-point Gaussian")
      ->check(CLI::IsMember({"cog", "br4", "gauss"}))->capture_default_str();
  c->add_option("--min-peak", o->min_peak,
                "a peak less than this over its column's background (DN) is invalid (default: 40/255 of the PGM's maxval)")
      ->check(within(1, 65535, true));
  c->add_option("--k-sigma", o->k_sigma, "a peak less than this many noise sigmas over its column's background is invalid (default 6; 0: off)")
      ->check(CLI::Range(0.0f, 1000.0f));
  c->add_option("--threshold", o->threshold, "cog: weights above this share of the peak's height over the background (default 0.1)")
      ->check(CLI::Range(0.0f, 0.49f));
  c->add_option("--out", o->out, "the CSV file (default: stdout)");
  c->add_option("--repeat", o->repeat, "extractions of the frame held in memory, for --stats' timing")
      ->check(within(1, 1000000, true))->capture_default_str();
  c->add_flag("--stats", o->stats, "columns, valid, and mega-pixels a second as JSON (on stderr when the CSV is on stdout)");
  return {c, [o] { return laser_line(*o); }};
}

}  // namespace cli
