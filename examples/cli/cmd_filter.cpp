// seamstream filter IN OUT [--pass-through AXIS:MIN:MAX]... [--sor K:MULT] [--voxel LEAF[:nearest]]
//                         [--units mm|m] [--stats]
// Paper 003's filters on a whole cloud (host/filters.hpp), in the order pass-through, outlier
// removal, voxel grid: each keeps what PCL 1.13's filter of the same name and parameters keeps
// (docs/filters.md). Lengths on the command line are in the file's unit (--units).
#include <chrono>
#include <cstdio>
#include <string>
#include <vector>

#include "cli_common.hpp"
#include "seamstream/drivers/cloud_io.hpp"
#include "seamstream/host/filters.hpp"

namespace cli {
namespace {

struct FilterOptions {
  std::string in, out, units = "mm", sor, voxel;
  std::vector<std::string> pass;
  bool stats = false, quiet = false;
};

int filter(const FilterOptions& o) {
  std::string err;
  refuse_outputs_over_inputs("filter", {{"IN", o.in}}, {{"OUT", o.out}});
  std::vector<ss::filters::Limit> limits;
  for (const auto& p : o.pass) limits.push_back(parse_limit(p));
  unsigned sor_k = 0;
  double sor_mult = 0;
  if (!o.sor.empty()) parse_sor(o.sor, &sor_k, &sor_mult);
  float leaf = 0;
  bool nearest = false;
  if (!o.voxel.empty()) {
    const auto c = o.voxel.find(':');
    nearest = c != std::string::npos && o.voxel.substr(c + 1) == "nearest";
    if (c != std::string::npos && !nearest) die("--voxel takes LEAF or LEAF:nearest (got '" + o.voxel + "')");
    double l = 0;
    if (!parse_real(o.voxel.substr(0, c), &l) || !(l > 0) || l > 3e38) die("--voxel: LEAF must be a positive length (got '" + o.voxel + "')");
    leaf = static_cast<float>(l);
    if (!(leaf > 0)) die("--voxel: LEAF " + o.voxel + " is below the smallest float; the voxel grid works in float (as PCL's)");
  }
  const std::vector<ss::Point> pts = read_whole_cloud(o.in, o.quiet);
  const auto t0 = Clock::now();
  ss::filters::Counts c;
  nlohmann::json steps = nlohmann::json::array();
  auto since = [](Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); };
  auto ts = Clock::now();
  std::vector<ss::Point> cur = ss::filters::pass_through(pts, limits, &c);  // drops NaN even with no limit
  steps.push_back({{"filter", "pass-through"}, {"limits", limits.size()}, {"out", cur.size()}, {"seconds", since(ts)}});
  double threshold = 0;
  if (sor_k != 0) {
    ts = Clock::now();
    std::vector<ss::Point> next;
    ss::filters::Counts sc;
    if (!ss::filters::statistical_outliers(cur, sor_k, sor_mult, &next, &sc, &threshold, &err)) die("filter: " + err, 1);
    c.outliers += sc.outliers;
    cur.swap(next);
    steps.push_back({{"filter", "statistical-outliers"}, {"k", sor_k}, {"mult", sor_mult}, {"threshold", threshold}, {"out", cur.size()},
                     {"seconds", since(ts)}});
  }
  if (leaf > 0) {
    ts = Clock::now();
    std::vector<ss::Point> next;
    ss::filters::Counts vc;
    if (!ss::filters::voxel_grid(cur, leaf, nearest, &next, &vc, &err)) die("filter: " + err, 1);
    c.merged += vc.merged;
    cur.swap(next);
    steps.push_back({{"filter", nearest ? "voxel-grid-nearest" : "voxel-grid"}, {"leaf", leaf}, {"out", cur.size()}, {"seconds", since(ts)}});
  }
  c.out = cur.size();
  const double seconds = std::chrono::duration<double>(Clock::now() - t0).count();
  auto w = ss::io::CloudWriter::create(o.out, {}, &err, false, o.units);  // written in the file's unit
  if (!w || !w->write(cur.data(), nullptr, nullptr, cur.size(), &err) || !w->close(&err)) die(err, 1);
  if (c.nonfinite > 0 && !o.quiet)
    std::fprintf(stderr, "seamstream: filter: %zu of %zu points had NaN or infinite coordinates and were dropped\n", c.nonfinite, c.in);
  if (o.stats) {
    const nlohmann::json j = {{"points_in", c.in}, {"points_out", c.out}, {"rejected", {{"nonfinite", c.nonfinite}, {"pass_through", c.outside},
                              {"outliers", c.outliers}}}, {"merged", c.merged}, {"balanced", c.balanced()}, {"steps", steps},
                              {"seconds", seconds}, {"units", o.units}};
    std::printf("%s\n", j.dump().c_str());
  }
  return 0;
}

}  // namespace

Command add_filter(CLI::App& app) {
  auto o = std::make_shared<FilterOptions>();
  CLI::App* c = app.add_subcommand("filter", "paper 003's filters on a whole cloud: pass-through, outlier removal, voxel grid (as PCL's)");
  c->add_option("IN", o->in, "the cloud (any format simplify reads)")->required();
  c->add_option("OUT", o->out, "the filtered cloud (.ply, .pcd, .xyz)")->required();
  c->add_option("--pass-through", o->pass, "AXIS:MIN:MAX, keep MIN <= AXIS <= MAX (repeatable: every limit applies)");
  c->add_option("--sor", o->sor, "K:MULT, statistical outlier removal: a point whose mean distance to its K nearest is above "
                "mean + MULT x standard deviation goes (K within 1..1000)");
  c->add_option("--voxel", o->voxel, "LEAF[:nearest], one point a voxel of side LEAF: the centroid, or the original point nearest it");
  c->add_option("--units", o->units, "length unit of the file and of every length given here")
      ->check(CLI::IsMember({"mm", "m"}))->capture_default_str();
  c->add_flag("--stats", o->stats, "print the counts as JSON on stdout");
  c->add_flag("--quiet", o->quiet, "no progress line, no warnings");
  return {c, [o] { return filter(*o); }};
}

}  // namespace cli
