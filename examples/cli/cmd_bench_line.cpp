// seamstream bench-line: the laser-line estimators' sub-pixel bias and RMS against the truth, over
// stripe widths, noise, clipping and a reflection (the figure of #10). Synthetic 8-bit frames:
// 4,000 columns, each with a Gaussian stripe at a random sub-pixel row, ambient light, pixel noise.
#include <cmath>

#include "cli_common.hpp"
#include "seamstream/optics/laser_line.hpp"

namespace cli {
namespace {
namespace op = seamstream::optics;

struct Case {
  const char* name;
  double sigma, noise, amp, reflection;  // reflection: a second stripe of this share, 30 rows lower
};

void measure(const Case& k, std::uint64_t seed) {
  constexpr std::uint32_t kW = 4000, kH = 96;
  ss::Rng rng(seed);
  std::vector<std::uint8_t> img(std::size_t{kW} * kH);
  std::vector<double> truth(kW);
  for (std::uint32_t c = 0; c < kW; ++c) {
    truth[c] = 30.0 + rng.uniform();
    for (std::uint32_t r = 0; r < kH; ++r) {
      const double d = (r - truth[c]) / k.sigma, d2 = (r - truth[c] - 30.0) / k.sigma;
      const double v = 10.0 + k.amp * std::exp(-0.5 * d * d) + k.reflection * k.amp * std::exp(-0.5 * d2 * d2) + k.noise * rng.normal();
      img[std::size_t{r} * kW + c] = static_cast<std::uint8_t>(std::clamp(std::lround(v), 0L, 255L));
    }
  }
  std::vector<unsigned char> mem(op::LineExtractor::required_bytes(kW) + 16);
  op::LineExtractor* x = op::LineExtractor::create(kW, ss::align_up(mem.data(), 16), mem.size() - 16);
  std::vector<op::LinePoint> out(kW);
  std::printf("%-30s", k.name);
  for (op::LineMethod m : {op::LineMethod::kCentreOfGravity, op::LineMethod::kBlaisRioux4, op::LineMethod::kGauss3}) {
    op::LineConfig cfg;
    cfg.method = m;
    (void)x->extract(op::Image{img.data(), kW, kH, kW, 1, 1}, cfg, out.data());
    double sum = 0, sq = 0;
    std::size_t n = 0;
    for (std::uint32_t c = 0; c < kW; ++c) {
      if (!out[c].valid) continue;
      const double e = static_cast<double>(out[c].row) - truth[c];
      sum += e;
      sq += e * e;
      ++n;
    }
    const double bias = n ? sum / static_cast<double>(n) : 0, rms = n ? std::sqrt(sq / static_cast<double>(n)) : 0;
    std::printf("  %+7.4f %6.4f %5.1f%%", bias, rms, 100.0 * static_cast<double>(n) / kW);
  }
  std::printf("\n");
}
}  // namespace

Command add_bench_line(CLI::App& app) {
  auto seed = std::make_shared<std::uint64_t>(3);
  CLI::App* c = app.add_subcommand("bench-line", "sub-pixel bias and RMS of the laser-line estimators on synthetic stripes");
  c->add_option("--seed", *seed, "seed of the synthetic frames")->check(within(0, 9007199254740992.0, true))->capture_default_str();
  return {c, [seed] {
            std::printf("%-30s  %-25s %-25s %-25s\n", "stripe (8-bit, amplitude 200)", "cog: bias rms valid", "br4: bias rms valid",
                        "gauss: bias rms valid");
            const Case cases[] = {
                {"sigma 1.0 px, noise 2", 1.0, 2, 200, 0}, {"sigma 1.5 px, noise 2", 1.5, 2, 200, 0},
                {"sigma 2.0 px, noise 2", 2.0, 2, 200, 0}, {"sigma 3.0 px, noise 2", 3.0, 2, 200, 0},
                {"sigma 4.0 px, noise 2", 4.0, 2, 200, 0}, {"sigma 2.0 px, no noise", 2.0, 0, 200, 0},
                {"sigma 2.0 px, noise 6", 2.0, 6, 200, 0}, {"sigma 2.0 px, clipped (x3)", 2.0, 2, 600, 0},
                {"sigma 2.0 px, reflection 0.6", 2.0, 2, 200, 0.6},
            };
            for (const Case& k : cases) measure(k, *seed);
            std::printf("bias and rms in pixels against the generator's centre; valid: columns found (a reflection of\n"
                        "0.7 or more of the stripe is flagged; this one, at 0.6, is not)\n");
            return 0;
          }};
}

}  // namespace cli
