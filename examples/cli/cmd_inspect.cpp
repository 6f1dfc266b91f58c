// seamstream inspect SCAN --nominal tprofile:KEY=VALUE,...|FILE --out deviations.ply --report report.json
//                         [--picture deviations.png] [--method ...] [--units mm|m]
// Paper 003's inspection (host/inspect.hpp): the scan registered onto the nominal plate
// (host/registration.hpp), each point's signed deviation from it (a PLY with a 'deviation'
// property, and a picture), and the dimensions measured from the registered scan: web height and
// thickness, flange width and thickness, web perpendicularity (plane fits) and the weld legs (the
// seam stage's, lib/seam). docs/inspection.md.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <string>
#include <vector>

#include "cli_common.hpp"
#include "deviation_picture.hpp"
#include "seam_common.hpp"
#include "seamstream/drivers/cloud_io.hpp"
#include "seamstream/host/inspect.hpp"
#include "seamstream/host/registration.hpp"

namespace cli {
namespace {

struct InspectOptions {
  std::string scan, nominal = "tprofile:", out, report, picture, method = "sac-ia+icp", units = "mm";
  double min_fitness = 0.5;
  bool quiet = false;
};

double median(std::vector<double> v) {
  if (v.empty()) return std::nan("");
  std::nth_element(v.begin(), v.begin() + static_cast<long>(v.size() / 2), v.end());
  return v[v.size() / 2];
}

// The weld legs: the median over the seam's vertices of each side (tack welds left out).
void add_legs(const SeamFileRun& seam, const ss::inspect::TProfile& t, std::vector<ss::inspect::Dimension>* dims) {
  for (int side : {-1, 1}) {
    std::vector<double> lf, lw;
    for (const auto& v : seam.vertices)
      if (v.side == side && v.joints != 0 && !(v.events & ss::seam::kSeamTack)) {
        lf.push_back(static_cast<double>(v.leg_flange_mm));
        lw.push_back(static_cast<double>(v.leg_web_mm));
      }
    for (int which = 0; which < 2; ++which) {
      ss::inspect::Dimension d;
      d.name = std::string(which ? "weld_leg_web_" : "weld_leg_flange_") + (side > 0 ? "right" : "left");
      d.nominal = t.weld_leg;
      d.points = lf.size();
      d.ok = lf.size() >= 3;
      d.measured = d.ok ? median(which ? lw : lf) : 0.0;
      if (!d.ok) d.why = "the seam stage found no weld on that side (docs/seam.md)";
      dims->push_back(d);
    }
  }
}

nlohmann::json dims_json(const std::vector<ss::inspect::Dimension>& dims) {
  nlohmann::json a = nlohmann::json::array();
  for (const auto& d : dims) {
    nlohmann::json j = {{"name", d.name}, {"nominal", d.nominal}, {"points", d.points}};
    if (d.ok) {
      j["measured"] = d.measured;
      j["deviation"] = d.measured - d.nominal;
      if (d.lower_bound) j["bound"] = "lower";
    } else {
      j["measured"] = nullptr;
      j["why"] = d.why;
    }
    a.push_back(j);
  }
  return a;
}

int inspect(const InspectOptions& o) {
  const auto t0 = Clock::now();
  // The scan, read once: its points (millimetres) and its seam.
  SeamFileOptions so;
  so.in = o.scan;
  so.units = o.units;
  so.say_units = false;  // inspect's files share its own --units (mm unless given)
  so.quiet = o.quiet;
  const SeamFileRun seam = seam_of_file(so);
  const std::vector<ss::Point>& scan = seam.points;
  ss::inspect::TProfile t;
  std::vector<ss::Point> nominal;
  const bool analytic = o.nominal.rfind("tprofile:", 0) == 0 || o.nominal == "tprofile";
  std::string err;
  if (analytic) {
    const std::string spec = o.nominal.size() > 9 ? o.nominal.substr(9) : "";
    const bool given_length = spec.find("length=") != std::string::npos;
    if (!ss::inspect::parse_tprofile(spec, &t, &err)) die("inspect: --nominal: " + err);
    if (!given_length && !scan.empty()) {
      // As long as the scan along its travel axis (its 0.1% .. 99.9%).
      std::vector<float> v;
      for (const auto& p : scan) v.push_back(ss::coord(p, seam.travel_axis));
      const std::size_t k = v.size() / 1000;
      std::nth_element(v.begin(), v.begin() + static_cast<long>(k), v.end());
      const float lo = v[k];
      std::nth_element(v.begin(), v.end() - 1 - static_cast<long>(k), v.end());
      t.length = std::max(1.0, static_cast<double>(v[v.size() - 1 - k] - lo));
    }
    nominal = ss::inspect::nominal_cloud(t, 0.5, 0, t.length);
  } else {
    nominal = read_whole_cloud(o.nominal, o.quiet);
    if (o.units == "m")
      for (auto& p : nominal) p.x_mm *= 1000, p.y_mm *= 1000, p.z_mm *= 1000;
  }
  ss::reg::RegisterOptions ro;
  ro.method = method_of(o.method);
  if (analytic) {
    // The T-profile turned half round about its vertical axis through its middle is itself.
    ss::reg::Transform half = ss::reg::Transform::Identity();
    half(0, 0) = half(1, 1) = -1;
    half(0, 3) = t.length;
    ro.symmetries.push_back(half);
  }
  ss::reg::RegisterResult r;
  if (!ss::reg::register_clouds(scan, nominal, ro, &r, &err)) die("inspect: " + err, 1);
  if (r.fine.fitness < o.min_fitness)
    die("inspect: the scan did not register onto the nominal: only " + std::to_string(100.0 * r.fine.fitness) +
            "% of it lies within " + std::to_string(r.fine_distance) + " mm of it (--min-fitness " + std::to_string(o.min_fitness) +
            "); is --nominal the plate that was scanned?",
        3);
  std::vector<ss::Point> placed(scan.size());
  for (std::size_t i = 0; i < scan.size(); ++i) placed[i] = ss::reg::apply(r.transform, scan[i]);
  std::vector<float> dev;
  ss::inspect::Deviations ds;
  std::vector<ss::inspect::Dimension> dims;
  if (analytic) {
    ds = ss::inspect::deviations(placed, t, &dev);
    dims = ss::inspect::dimensions(placed, t);
    add_legs(seam, t, &dims);
  } else {
    // A nominal file has no sides to be inside of: the distance to its nearest point, unsigned.
    dev = ss::reg::distances(placed, nominal);
    ds = ss::inspect::summarise(dev);
  }
  // The deviations PLY: the registered points (in the file's unit) and their deviation (mm).
  {
    const float from_mm = o.units == "m" ? 1e-3f : 1.0f;
    std::vector<ss::Point> pts = placed;
    for (auto& p : pts) p.x_mm *= from_mm, p.y_mm *= from_mm, p.z_mm *= from_mm;
    std::vector<ss::io::Property> props(1);
    props[0].name = "deviation";
    std::vector<unsigned char> ex(4 * pts.size());
    std::memcpy(ex.data(), dev.data(), ex.size());
    auto w = ss::io::CloudWriter::create(o.out, props, &err, false, o.units);  // in the files' unit (from_mm)
    if (!w || !w->write(pts.data(), nullptr, ex.data(), pts.size(), &err) || !w->close(&err)) die(err, 1);
  }
  const double clip = std::max(0.3, ds.p95_abs);
  if (!o.picture.empty() && !DeviationPicture::write(o.picture, placed, dev, clip, &err)) die(err, 1);
  const nlohmann::json loose = unconstrained_json(r.fine.unconstrained), tr = transform_json(r.transform);
  nlohmann::json rep = {
      {"scan", o.scan},
      {"points_in", seam.points_in},
      {"points_nonfinite", seam.nonfinite},
      {"points_inspected", placed.size()},
      {"balanced", seam.points_in == seam.nonfinite + placed.size()},
      {"nominal", analytic ? nlohmann::json{{"tprofile", {{"length", t.length}, {"flange_width", t.flange_width},
                                                           {"flange_thickness", t.flange_thickness}, {"web_height", t.web_height},
                                                           {"web_thickness", t.web_thickness}, {"weld_leg", t.weld_leg},
                                                           {"convexity", t.convexity}}}}
                           : nlohmann::json{{"file", o.nominal}, {"points", nominal.size()}}},
      {"registration", {{"method", o.method}, {"fitness", r.fine.fitness}, {"rmse_mm", r.fine.rmse}, {"iterations", r.fine.iterations},
                        {"rotation_deg", ss::reg::rotation_deg(r.transform)}, {"translation_mm", r.transform.topRightCorner<3, 1>().norm()},
                        {"ambiguous", r.ambiguous}, {"weak_axis_slid", r.slid}, {"unconstrained", loose}, {"transform", tr}}},
      {"deviation_mm", {{"signed", analytic}, {"mean", ds.mean}, {"rms", ds.rms}, {"p95_abs", ds.p95_abs}, {"max_abs", ds.max_abs},
                        {"within_0.3", ds.within_0_3}, {"beyond_1", ds.beyond_1}, {"rms_within_1", ds.rms_within_1},
                        {"picture_scale", clip}}},
      {"dimensions_mm", dims_json(dims)},
      {"seam_vertices", seam.vertices.size()},
      {"seconds", std::chrono::duration<double>(Clock::now() - t0).count()}};
  std::ofstream f(o.report);
  if (!(f << rep.dump(2) << "\n") || !f.flush()) die("inspect: cannot write " + o.report, 1);
  if (!o.quiet) {
    std::fprintf(stderr, "seamstream: inspect: %zu points, deviation rms %.3f mm (%.3f without the %zu beyond 1 mm), 95%% within %.3f mm, "
                 "largest %.3f mm; %.1f%% within +-0.3 mm%s\n", placed.size(), ds.rms, ds.rms_within_1, ds.beyond_1, ds.p95_abs, ds.max_abs,
                 100.0 * ds.within_0_3,
                 o.picture.empty() ? "" : (", picture at full colour from +-" + std::to_string(clip).substr(0, 5) + " mm").c_str());
    for (const auto& d : dims) {
      if (d.ok)
        std::fprintf(stderr, "  %-28s %9.3f  (nominal %.3f, %+.3f)%s\n", d.name.c_str(), d.measured, d.nominal, d.measured - d.nominal,
                     d.lower_bound ? "  at least: the scan sees its edge only so far down" : "");
      else
        std::fprintf(stderr, "  %-28s not measured: %s\n", d.name.c_str(), d.why.c_str());
    }
  }
  return 0;
}

}  // namespace

Command add_inspect(CLI::App& app) {
  auto o = std::make_shared<InspectOptions>();
  CLI::App* c = app.add_subcommand("inspect", "a scan against the nominal plate: deviations (PLY, picture) and dimensions (JSON)");
  c->add_option("SCAN", o->scan, "the scan (any format simplify reads; profiles from its structure, as seam)")->required();
  c->add_option("--nominal", o->nominal, "tprofile:KEY=VALUE,... (flange_width, flange_thickness, web_height, web_thickness, weld_leg, "
                "convexity, length; mm; the simulator's defaults for the rest) or a cloud FILE of the nominal surface")
      ->capture_default_str();
  c->add_option("--out", o->out, "deviations.ply: the registered scan with each point's deviation (mm)")->required();
  c->add_option("--report", o->report, "report.json: registration, deviation summary, dimensions against the nominal")->required();
  c->add_option("--picture", o->picture, "deviations.png: the deviations in colour, top view and cross-section");
  add_method_option(c, &o->method, "registration: sac-ia+icp (any pose), icp or point-to-plane (the scan already near the nominal)");
  c->add_option("--units", o->units, "length unit of the files (the nominal's KEYs are mm)")->check(CLI::IsMember({"mm", "m"}))
      ->capture_default_str();
  c->add_option("--min-fitness", o->min_fitness, "below this share of the scan on the nominal: exit 3")->check(CLI::Range(0.0, 1.0))
      ->capture_default_str();
  c->add_flag("--quiet", o->quiet, "no progress line, no summary");
  return {c, [o] { return inspect(*o); }};
}

}  // namespace cli
