// seamstream register SOURCE TARGET [--method icp|point-to-plane|sac-ia+icp] [--units mm|m]
//                                   [--out T.txt] [--aligned OUT] [--stats]
// Paper 003's registration (host/registration.hpp): the rigid transform taking SOURCE onto
// TARGET, written as a 4 x 4 matrix, row-major, one row a line, the translation in the clouds'
// own unit. Exit 3, with the fitness on stderr and no transform written, when too little of
// SOURCE lands on TARGET to trust it.
#include <cstdio>
#include <fstream>
#include <string>
#include <vector>

#include "cli_common.hpp"
#include "seamstream/drivers/cloud_io.hpp"
#include "seamstream/host/registration.hpp"

namespace cli {
namespace {

struct RegisterCliOptions {
  std::string source, target, method = "sac-ia+icp", units = "mm", out, aligned;
  double max_distance = 0, fine_leaf = -1, min_fitness = 0.5;
  unsigned max_iterations = 100;
  std::uint64_t seed = 1;
  bool stats = false, quiet = false;
};

std::string matrix_text(const ss::reg::Transform& t) {
  std::string s;
  char buf[64];
  for (int r = 0; r < 4; ++r) {
    for (int c = 0; c < 4; ++c) {
      std::snprintf(buf, sizeof buf, "%s%.12g", c ? " " : "", t(r, c));
      s += buf;
    }
    s += '\n';
  }
  return s;
}

}  // namespace

nlohmann::json unconstrained_json(unsigned bits) {
  static const char* kAxes[6] = {"rx", "ry", "rz", "tx", "ty", "tz"};
  nlohmann::json loose = nlohmann::json::array();
  for (unsigned k = 0; k < 6; ++k)
    if (bits & (1u << k)) loose.push_back(kAxes[k]);
  return loose;
}

ss::reg::Method method_of(const std::string& name) {
  return name == "icp" ? ss::reg::Method::kIcp : name == "point-to-plane" ? ss::reg::Method::kPointToPlane : ss::reg::Method::kSacIaIcp;
}

void add_method_option(CLI::App* c, std::string* method, const std::string& help) {
  c->add_option("--method", *method, help)->check(CLI::IsMember({"icp", "point-to-plane", "sac-ia+icp"}))->capture_default_str();
}

nlohmann::json transform_json(const ss::reg::Transform& t) {
  nlohmann::json rows = nlohmann::json::array();
  for (int i = 0; i < 4; ++i) rows.push_back({t(i, 0), t(i, 1), t(i, 2), t(i, 3)});
  return rows;
}

namespace {

nlohmann::json result_json(const ss::reg::RegisterResult& r, const RegisterCliOptions& o) {
  const nlohmann::json loose = unconstrained_json(r.fine.unconstrained), t = transform_json(r.transform);
  nlohmann::json j = {{"method", o.method}, {"units", o.units}, {"source_points", r.source_points}, {"target_points", r.target_points},
                      {"fitness", r.fine.fitness}, {"rmse", r.fine.rmse}, {"iterations", r.fine.iterations},
                      {"converged", r.fine.converged}, {"correspondence_distance", r.fine_distance}, {"resolution", r.resolution},
                      {"fine_leaf", r.fine_leaf}, {"rotation_deg", ss::reg::rotation_deg(r.transform)},
                      {"translation", r.transform.topRightCorner<3, 1>().norm()}, {"unconstrained", loose}, {"weakest", r.fine.weakest}, {"transform", t},
                      {"seconds", {{"coarse", r.seconds_coarse}, {"fine", r.seconds_fine}}}};
  if (r.weak || r.slid)
    j["slide"] = {{"axis", {r.fine.weak_axis.x(), r.fine.weak_axis.y(), r.fine.weak_axis.z()}}, {"by_extent", r.slid},
                  {"span_source", r.span_source}, {"span_target", r.span_target},
                  {"unslid_transform", transform_json(r.unslid)}, {"unslid_rmse", r.unslid_rmse}};
  if (o.method == "sac-ia+icp")
    j["coarse"] = {{"leaf", r.coarse_leaf}, {"feature_radius", r.feature_radius}, {"source_points", r.coarse_source},
                   {"target_points", r.coarse_target}, {"keypoints", r.keypoints}, {"hypotheses", r.hypotheses},
                   {"error", r.coarse_error}, {"ambiguous", r.ambiguous}};
  return j;
}

int register_cmd(const RegisterCliOptions& o) {
  const std::vector<ss::Point> src = read_whole_cloud(o.source, o.quiet), tgt = read_whole_cloud(o.target, o.quiet);
  ss::reg::RegisterOptions ro;
  ro.method = method_of(o.method);
  ro.max_distance = o.max_distance;
  ro.fine_leaf = o.fine_leaf;
  ro.max_iterations = o.max_iterations;
  ro.seed = o.seed;
  ss::reg::RegisterResult r;
  std::string err;
  if (!ss::reg::register_clouds(src, tgt, ro, &r, &err)) die("register: " + err, 1);
  nlohmann::json j = result_json(r, o);
  if (o.stats) std::printf("%s\n", j.dump().c_str());
  if (r.fine.fitness < o.min_fitness) {
    std::fprintf(stderr,
                 "seamstream: register: did not converge: only %.1f%% of SOURCE lies within %g of TARGET after %u iterations "
                 "(--min-fitness %g); no transform written. Try --method sac-ia+icp for a cloud in an unknown pose, or a larger "
                 "--max-distance\n",
                 100.0 * r.fine.fitness, r.fine_distance, r.fine.iterations, o.min_fitness);
    return 3;
  }
  if (!o.quiet) {
    if (r.ambiguous)
      std::fprintf(stderr, "seamstream: register: another pose fits as well (a symmetric part); the one with the smaller rotation was taken\n");
    if (r.weak && !r.slid)
      std::fprintf(stderr, "seamstream: register: the shapes hardly fix the position along %s (an extruded profile), and the "
                   "two clouds span different lengths (%g, %g), so their ends cannot either: that translation is uncertain\n",
                   j["slide"]["axis"].dump().c_str(), r.span_source, r.span_target);
    if (r.fine.unconstrained)
      std::fprintf(stderr, "seamstream: register: the target's planes leave %s undetermined (an extruded shape slides along itself); "
                   "those stay where the start put them\n", j["unconstrained"].dump().c_str());
    if (!r.fine.converged)
      std::fprintf(stderr, "seamstream: register: ICP stopped at --max-iterations %u before its steps fell below epsilon\n", o.max_iterations);
  }
  const std::string text = matrix_text(r.transform);
  if (o.out.empty() || o.out == "-") {
    if (!o.stats) std::fputs(text.c_str(), stdout);
  } else {
    std::ofstream f(o.out);
    if (!(f << text) || !(f.flush())) die("register: cannot write " + o.out, 1);
  }
  if (!o.aligned.empty()) {
    std::vector<ss::Point> moved(src.size());
    for (std::size_t i = 0; i < src.size(); ++i) moved[i] = ss::reg::apply(r.transform, src[i]);
    auto w = ss::io::CloudWriter::create(o.aligned, {}, &err, false, o.units);  // in the files' unit
    if (!w || !w->write(moved.data(), nullptr, nullptr, moved.size(), &err) || !w->close(&err)) die(err, 1);
  }
  return 0;
}

}  // namespace

Command add_register(CLI::App& app) {
  auto o = std::make_shared<RegisterCliOptions>();
  CLI::App* c = app.add_subcommand("register", "the rigid transform taking one cloud onto another (ISS + FPFH + SAC-IA, then ICP)");
  c->add_option("SOURCE", o->source, "the cloud to move (any format simplify reads)")->required();
  c->add_option("TARGET", o->target, "the cloud it is moved onto: a scan, or the nominal plate")->required();
  add_method_option(c, &o->method, "sac-ia+icp: coarse then fine, for any pose; icp, point-to-plane: fine only, from where SOURCE is");
  c->add_option("--units", o->units, "length unit of the files and of every length given here")
      ->check(CLI::IsMember({"mm", "m"}))->capture_default_str();
  c->add_option("--out", o->out, "T.txt: the 4 x 4 transform, row-major, one row a line (default: stdout)");
  c->add_option("--aligned", o->aligned, "write SOURCE moved by the transform (.ply, .pcd, .xyz)");
  c->add_option("--max-distance", o->max_distance, "ICP's correspondence distance (default: from the data, docs/registration.md)")
      ->check(CLI::NonNegativeNumber);
  c->add_option("--fine-leaf", o->fine_leaf, "thin SOURCE to one point a voxel of this side for ICP (0: every point; default: from the data)");
  c->add_option("--max-iterations", o->max_iterations, "ICP iterations at most (each of its two passes)")
      ->check(CLI::Range(1u, 100000u))->capture_default_str();
  c->add_option("--min-fitness", o->min_fitness, "below this share of SOURCE within the correspondence distance: exit 3")
      ->check(CLI::Range(0.0, 1.0))->capture_default_str();
  c->add_option("--seed", o->seed, "the coarse stage's random samples")->capture_default_str();
  c->add_flag("--stats", o->stats, "print fitness, RMSE, iterations and the transform as JSON on stdout");
  c->add_flag("--quiet", o->quiet, "no progress line, no warnings");
  return {c, [o] { return register_cmd(*o); }};
}

}  // namespace cli
