// Helpers shared by the commands: the --stats JSON, file identity.
#include "cli_common.hpp"

#include <sys/stat.h>

namespace cli {

nlohmann::json stats_json(const ss::Stats& s, const ss::Derived& d, const ss::Config& c, double seconds,
                          std::size_t state_bytes) {
  const double in = static_cast<double>(s.points_in);
  nlohmann::json j;
  j["points_in"] = s.points_in;
  j["points_out"] = s.kept();
  j["keep_rate"] = in > 0 ? static_cast<double>(s.kept()) / in : 0.0;
  j["kept_flat"] = s.kept_flat;
  j["kept_steep"] = s.kept_steep;
  j["represented"] = s.represented;
  j["rejected"] = {{"nonfinite", s.rejected_nonfinite}, {"outside", s.rejected_outside}, {"late", s.rejected_late},
                   {"budget", s.rejected_budget}, {"total", s.rejected_total()}};
  j["balanced"] = s.balanced();
  j["seconds"] = seconds;
  j["mpts_per_s"] = seconds > 0 ? in / seconds / 1e6 : 0.0;
  j["state_bytes"] = state_bytes;
  j["mode"] = ss::mode_name(c.mode);
  j["cell_mm"] = d.cell_mm;
  j["line_spacing_mm"] = d.line_spacing_mm;
  j["travel_step_mm"] = d.travel_step_mm;
  j["threshold"] = d.threshold;
  j["curvature_median"] = d.curvature_median;
  j["curvature_mean"] = d.curvature_mean;
  j["flat_rate"] = d.flat_rate;
  j["steep_rate"] = d.steep_rate;
  j["floor_cells"] = s.floor_cells;
  j["scanlines"] = s.scanlines;
  j["cells"] = {{"flat", s.cells_flat}, {"steep", s.cells_steep}, {"sparse", s.cells_sparse},
                {"neighbourhood_fits", s.cells_neighbourhood}};
  j["degraded"] = {{"forced_finishes", s.forced_finishes}, {"aged_finishes", s.aged_finishes},
                   {"cell_overflow_points", s.cell_overflow_points}, {"front_jumps", s.front_jumps},
                   {"oversize_scanlines", s.scanlines_oversize}};
  j["peak_live_cells"] = s.peak_live_cells;
  j["peak_live_points"] = s.peak_live_points;
  return j;
}

void print_stats_json(std::FILE* o, const ss::Stats& s, const ss::Derived& d, const ss::Config& c, double seconds,
                      std::size_t state_bytes, const nlohmann::json& extra) {
  nlohmann::json j = stats_json(s, d, c, seconds, state_bytes);
  if (extra.is_object()) j.update(extra);
  std::fprintf(o, "%s\n", j.dump().c_str());
}

bool same_file(const std::string& a, const std::string& b) {
  struct stat sa {}, sb {};
  return stat(a.c_str(), &sa) == 0 && stat(b.c_str(), &sb) == 0 && sa.st_dev == sb.st_dev && sa.st_ino == sb.st_ino;
}

}  // namespace cli
