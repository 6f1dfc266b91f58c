// seamstream sim OUT.ply [sim options]: a simulated T-profile scan written to a file.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

#include "cli_common.hpp"
#include "seamstream/drivers/cloud_io.hpp"
#include "seamstream/host/sim.hpp"

#include <cmath>

namespace cli {

namespace {
struct SimOptions {
  std::string out, frames, truth_seam;
  double truth_step_mm = 1.0;
  std::uint32_t frame_width = 800, frame_height = 480;
  double flat_mm = std::nan("");
  FrameLook look;
  ss::SimConfig sc;
  SimUdpOptions udp;
};

// The true seam of the scan, a row every truth_step_mm per side a sensor sees (the columns of
// seamstream seam's CSV that the simulator knows).
void write_truth_seam(const SimOptions& o) {
  const ss::ProfileSim sim(o.sc);
  const std::string tmp = o.truth_seam + ".tmp";
  std::FILE* f = std::fopen(tmp.c_str(), "w");
  if (f == nullptr) die("sim: cannot write " + o.truth_seam, 1);
  std::fputs("side,travel_mm,x,y,z,toe_flange_x,toe_flange_y,toe_flange_z,toe_web_x,toe_web_y,toe_web_z,leg_mm,convexity_mm,"
             "root_gap_mm,tack\n", f);
  const std::size_t steps = static_cast<std::size_t>(std::floor(static_cast<double>(o.sc.length_mm) / o.truth_step_mm)) + 1;
  for (int side : {-1, 1}) {
    if (side < 0 && o.sc.sensors < 2) continue;  // one sensor sees the right weld only
    for (std::size_t k = 0; k < steps; ++k) {
      const float x = static_cast<float>(static_cast<double>(k) * o.truth_step_mm);
      const ss::SimSeamTruth t = sim.seam_truth(x, side);
      std::fprintf(f, "%d,%.4f,%.4f,%.5f,%.5f,%.4f,%.5f,%.5f,%.4f,%.5f,%.5f,%.4f,%.4f,%.4f,%d\n", side, static_cast<double>(x),
                   static_cast<double>(x), static_cast<double>(t.root[0]), static_cast<double>(t.root[1]), static_cast<double>(x),
                   static_cast<double>(t.toe_flange[0]), static_cast<double>(t.toe_flange[1]), static_cast<double>(x),
                   static_cast<double>(t.toe_web[0]), static_cast<double>(t.toe_web[1]), static_cast<double>(t.leg_mm),
                   static_cast<double>(t.convexity_mm), static_cast<double>(t.root_gap_mm), t.tack ? 1 : 0);
    }
  }
  if (std::fclose(f) != 0 || std::rename(tmp.c_str(), o.truth_seam.c_str()) != 0) die("sim: cannot write " + o.truth_seam, 1);
}

int write_sim(const SimOptions& o) {
  const ss::SimConfig& sc = o.sc;
  ss::ProfileSim sim(sc);
  std::vector<ss::io::Property> props = {{"intensity", {'F', 4}, 0}, {"label", {'U', 1}, 4}, {"sensor", {'U', 1}, 5},
                                         {"profile", {'U', 4}, 6}};
  std::string err;
  auto w = ss::io::CloudWriter::create(o.out, props, &err, false);
  if (!w) die(err, 1);
  std::vector<ss::Point> buf(sim.max_points());
  std::vector<unsigned char> ex(sim.max_points() * 10);
  ss::Scanline l;
  Progress progress(!o.udp.quiet);
  std::size_t lines = 0;
  while (sim.next(buf.data(), &l)) {
    for (std::size_t i = 0; i < l.count; ++i) {
      unsigned char* e = ex.data() + i * 10;
      std::memcpy(e, &buf[i].intensity, 4);
      e[4] = static_cast<unsigned char>(ss::sim_label(buf[i].tag));
      e[5] = static_cast<unsigned char>(ss::sim_sensor(buf[i].tag));
      const std::uint32_t seq = l.header.sequence;
      std::memcpy(e + 6, &seq, 4);
    }
    if (!w->write(buf.data(), nullptr, ex.data(), l.count, &err)) die(err, 1);
    progress.update(static_cast<double>(++lines) / static_cast<double>(sim.scanlines()), w->written());
  }
  progress.done();
  if (!w->close(&err)) die(err, 1);
  if (!o.truth_seam.empty()) write_truth_seam(o);
  std::fprintf(stderr, "seamstream: wrote %llu points in %zu scanlines to %s\n",
               static_cast<unsigned long long>(w->written()), lines, o.out.c_str());
  return 0;
}
}  // namespace

Command add_sim(CLI::App& app) {
  auto o = std::make_shared<SimOptions>();
  CLI::App* c = app.add_subcommand("sim", "a simulated T-profile scan to a file, or (--udp) as live SSPF packets");
  c->add_option("OUT", o->out, "the scan (PLY with label, sensor, profile per point)");
  add_sim_options(c, &o->sc);
  c->add_flag("--quiet", o->udp.quiet, "no progress line");
  CLI::Option* ts = c->add_option("--truth-seam", o->truth_seam, "FILE.csv: the scan's true seam (root, toes, legs per side)");
  c->add_option("--truth-step-mm", o->truth_step_mm, "a truth row every this much travel")->check(within(0.01, 1000))->needs(ts)
      ->capture_default_str();
  CLI::App* u = c;  // the emulator's options: they need --udp
  CLI::Option* to = u->add_option("--udp", o->udp.udp, "HOST:PORT: the scanner emulator, the scan as SSPF packets");
  u->add_option("--rate", o->udp.rate, "profiles a second per sensor")->check(within(0.1, 1e6))->needs(to)->capture_default_str();
  u->add_option("--encoding", o->udp.encoding, "point encoding")->check(CLI::IsMember({"int16", "xyz"}))->needs(to)
      ->capture_default_str();
  u->add_option("--loops", o->udp.loops, "passes over the scan")->check(within(1, 1e6, true))->needs(to)->capture_default_str();
  u->add_option("--mtu", o->udp.mtu, "link MTU: datagrams of at most MTU - 28 bytes")->check(within(576, 9000, true))->needs(to)
      ->capture_default_str();
  u->add_flag("--intensity", o->udp.intensity, "send intensities too")->needs(to);
  CLI::Option* fr = c->add_option("--frames", o->frames, "DIR: camera frames of the scan (PGM), calib.yml and truth.csv");
  c->add_option("--frame-width", o->frame_width, "frame columns")->check(within(64, 8192, true))->needs(fr)->capture_default_str();
  c->add_option("--frame-height", o->frame_height, "frame rows")->check(within(32, 8192, true))->needs(fr)->capture_default_str();
  c->add_option("--flat-target-mm", o->flat_mm, "frames of a flat target at this height instead (for calibrate-plane)")
      ->check(within(-100, 200))->needs(fr);
  c->add_option("--frame-bits", o->look.bits, "bits a pixel: 8, or 12 and 16 (16-bit PGM)")->check(CLI::IsMember({8, 12, 16}))
      ->needs(fr)->capture_default_str();
  c->add_option("--stripe-peak", o->look.peak, "the stripe's brightness, of full scale (above 1 it clips)")
      ->check(within(0.05, 4))->needs(fr)->capture_default_str();
  c->add_option("--speckle", o->look.speckle, "laser speckle contrast (0: none)")->check(within(0, 1))->needs(fr)
      ->capture_default_str();
  c->add_option("--reflection", o->look.reflection, "the web's stripe reflected in the flange, of its brightness (0: none)")
      ->check(within(0, 1))->needs(fr)->capture_default_str();
  return {c, [o] {
            if (!o->frames.empty()) return sim_frames(o->frames, o->sc, o->frame_width, o->frame_height, o->flat_mm, o->look);
            if (!o->udp.udp.empty()) {
              if (!o->out.empty()) die("sim: give OUT or --udp, not both");
              return sim_udp(o->udp, o->sc);
            }
            if (o->out.empty()) die("sim needs OUT.ply (or --udp HOST:PORT)");
            return write_sim(*o);
          }};
}

}  // namespace cli
