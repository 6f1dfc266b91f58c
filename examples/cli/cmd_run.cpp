// seamstream run --source udp://|pcap:|file: [--sink udp://|can:]: scanlines through the pipeline,
// the reduced cloud to a file and to the robot. The sources are in run_source_*.cpp (run_sources.hpp),
// the robot link in run_link.cpp, the live pipeline in run_pipeline.hpp.
#include <cstring>

#include "run_link.hpp"
#include "run_robot.hpp"
#include "run_sources.hpp"

namespace cli {

namespace {

// A cloud file (anything simplify reads), with --out as OUT; with --sink its cells also go to the
// robot. A file has no deadline, so the link sets the pace: when the sink's queue is full the
// reader waits for it (with --budget-bps, at the budget) and nothing is dropped.
int run_file(const RunOptions& o) {
  if (!o.robot.spec.empty()) {
    SeamFileOptions so;
    so.in = o.listen.source.substr(5);
    if (o.stage.axis_given()) so.travel_axis = o.stage.travel_axis;
    so.transform = o.transform;
    so.tc = o.seam_tc;
    so.quiet = o.quiet;
    return run_file_robot(o.robot, so, o.stats);
  }
  SimplifyOptions so;
  so.in = o.listen.source.substr(5);
  so.out = o.out.empty() ? "/dev/null" : o.out;
  so.stage = o.stage;
  so.filt = o.filt;
  so.stats = o.stats;
  so.quiet = o.quiet;
  so.threads = o.threads;
  if (!o.raw_out.empty()) die("--raw-out goes with a live or recorded source, udp://, usb:, pcap:, usbcap:, frames: or v4l2: (a file is its own raw cloud)");
  LivePipeline pl;
  RobotLink link;
  open_link(o, pl, link);
  if (!link.enc) return simplify_file(so);
  // lib's pipeline encodes the cells (simplify_file's make_pipeline); its encoder is the link's.
  so.frames = &link.ec;
  so.now_ns = &mono_ns;
  so.on_encoder = [&](pr::frame::Encoder* enc) { use_encoder(link, pl, enc); };
  so.on_frame = [&](const std::uint8_t* f, std::size_t n) {
    for (;;) {  // room in the sink's queue before the frame goes in
      pl.sink->pump(mono_ns());
      if (pl.sink->queued() + 1 < o.queue) break;
      std::this_thread::sleep_for(std::chrono::microseconds(200));  // the link's pace, not a race
    }
    LivePipeline::on_frame(&pl, f, n);
    if (pl.failed) die(pl.err, 1);
  };
  so.finish = [&] {
    nlohmann::json extra;
    extra["sink"] = close_link(link, pl);
    if (pl.failed) die(pl.err, 1);
    return extra;
  };
  return simplify_file(so);
}

// --seam: --seam-out opened; the seam stage itself is made with the pipeline (make_seam_stage, or pipe's with --sink).
void open_seam(const RunOptions& o, LivePipeline& pl) {
  pl.seam = true;
  if (!o.seam_out.empty()) {
    pl.seam_csv = std::fopen(o.seam_out.c_str(), "w");
    if (pl.seam_csv == nullptr) die("run: cannot write --seam-out " + o.seam_out, 1);
    write_seam_header(pl.seam_csv);
  }
}

// The seam stage's configuration, whichever thread runs it.
ss::pipeline::SeamStageConfig seam_stage_config(const RunOptions& o, const ss::Config& cfg) {
  ss::pipeline::SeamStageConfig sc;
  sc.joint.travel_axis = cfg.travel_axis;
  sc.tracker = o.seam_tc;
  sc.tracker.travel_axis = cfg.travel_axis;
  sc.max_points = 65536;
  return sc;
}
void make_seam_stage(const RunOptions& o, const ss::Config& cfg, LivePipeline& pl);

// lib's pipeline for the run, in pl.arena: the stream filter, the simplifier, the seam stage and
// the link's encoder as the options ask; what leaves goes to pl's hooks.
void make_pipeline(const RunOptions& o, const ss::Config& cfg, const ss::Budget& bud, RobotLink& link, LivePipeline& pl) {
  ss::pipeline::PipelineConfig pc;
  ss::pipeline::PipelineBudget pb;
  pc.core = cfg;
  pb.core = bud;
  pc.filter = stream_filter_config(o.filt, std::max<std::uint32_t>(ss::Budget{}.max_scanline, o.ring_points), &pc.filter_cfg);
  if (pl.seam && link.enc) {  // the seam's vertices go into the link's encoder, with the cloud's frames: pipe's
    pc.seam = true;
    pc.seam_cfg = seam_stage_config(o, cfg);
  }
  if (link.enc) {
    pc.frames = true;
    pc.encoder = link.ec;
  }
  if (!pl.xf.empty()) pc.transform = pl.xf.data();
  const std::size_t need = ss::pipeline::Pipeline::required_bytes(pc, pb);
  if (need == 0) die("the stream filter's or the seam's options are not usable");
  pl.arena.resize(need + ss::kArenaAlignment);
  ss::pipeline::PipelineHooks hooks;
  hooks.on_points = &LivePipeline::on_emit;
  hooks.on_frame = &LivePipeline::on_frame;
  hooks.on_vertex = &LivePipeline::on_vertex;
  hooks.ctx = &pl;
  hooks.now_ns = &mono_ns;
  ss::Status st;
  ss::pipeline::SeamStagePart part;
  pl.pipe = ss::pipeline::Pipeline::create(pc, pb, ss::align_up(pl.arena.data(), ss::kArenaAlignment), need, hooks, &st, &part);
  if (pl.pipe == nullptr && part == ss::pipeline::SeamStagePart::kTracker) die("seam: --window-mm must be at least --seam-step-mm");
  if (pl.pipe == nullptr && part == ss::pipeline::SeamStagePart::kJoint) die("seam: the joint options are out of range");
  if (pl.pipe == nullptr) die(std::string("configuration rejected: ") + ss::status_name(st));
  pl.stage = &pl.pipe->simplifier();
  if (link.enc) use_encoder(link, pl, pl.pipe->encoder());
  else if (pl.seam) make_seam_stage(o, cfg, pl);
}

// --threads N > 1: the stream filter, the split reduction and the seam stage (LivePipeline's
// split members) instead of lib's pipeline. The seam stage is not split: it reads each raw profile
// of every sensor in input order (the tracker pairs the two sides' joints across sensors), on the
// stage thread ahead of the split or on a thread of its own (a live source), as with one thread,
// so its vertices are those of --threads 1 bit for bit. The lanes are stepped by lanes - 1 threads, and by this one whenever a
// lane's input (two profiles: SplitStage::input_points, not deep) is full.
void make_split_pipeline(const RunOptions& o, const ss::Config& cfg, const ss::Budget& bud, LivePipeline& pl) {
  std::string err;
  // Lines come at the sensor's pace: an idle lane sleeps 20 us rather than spin on the cores the
  // receiving thread needs.
  pl.split = SplitStage::make(cfg, bud, o.threads, &LivePipeline::on_split_emit, &pl, pl.busy.get(), &err, 20, false);
  if (!pl.split) die(err);
  pl.filter = std::make_unique<StreamFilterStage>(o.filt, std::max<std::uint32_t>(bud.max_scanline, o.ring_points));
  if (!pl.xf.empty()) pl.moved.resize(std::max<std::uint32_t>(bud.points_per_cell, 4096));
  if (pl.seam) make_seam_stage(o, cfg, pl);
}

// --seam without the link's encoder: the seam stage in LivePipeline's seam_stage, fed the raw
// profiles in input order (LivePipeline::push_seam) by the stage thread or, for a live source, a
// thread of its own (receive_threaded): lib's pipeline runs without it.
void make_seam_stage(const RunOptions& o, const ss::Config& cfg, LivePipeline& pl) {
  const ss::pipeline::SeamStageConfig sc = seam_stage_config(o, cfg);
  const std::size_t need = ss::pipeline::SeamStage::required_bytes(sc);
  if (need == 0) die("the seam's options are not usable");
  pl.seam_arena.resize(need + ss::kArenaAlignment);
  ss::Status st;
  ss::pipeline::SeamStagePart part;
  pl.seam_stage = ss::pipeline::SeamStage::create(sc, ss::align_up(pl.seam_arena.data(), ss::kArenaAlignment), need,
                                                  &LivePipeline::on_vertex, &pl, &st, &part);
  if (pl.seam_stage == nullptr && part == ss::pipeline::SeamStagePart::kTracker) die("seam: --window-mm must be at least --seam-step-mm");
  if (pl.seam_stage == nullptr && part == ss::pipeline::SeamStagePart::kJoint) die("seam: the joint options are out of range");
  if (pl.seam_stage == nullptr) die(std::string("seam: configuration rejected: ") + ss::status_name(st));
  if (!pl.xf.empty()) pl.seam_stage->set_transform(pl.xf.data());
}

// End of scan for the seam (the pipeline's flush sent its last vertices): --seam-out closed, the counters.
nlohmann::json close_seam(const RunOptions& o, LivePipeline& pl) {
  const ss::pipeline::SeamStage& seam = *pl.seam_of();
  const auto& ts = seam.tracker_stats();
  const std::uint64_t profiles = seam.stats().profiles;
  nlohmann::json j = {{"profiles", profiles}, {"profiles_with_joint", seam.stats().profiles_with_joint}, {"joints", ts.joints},
                      {"vertices", ts.vertices}, {"lost", ts.lost}, {"tacks", ts.tacks}, {"gaps", ts.gaps},
                      {"joints_outliers", ts.joints_outliers},
                      {"extract_us_per_profile", profiles ? 1e-3 * static_cast<double>(pl.seam_time_ns()) / static_cast<double>(profiles) : 0.0}};
  if (pl.seam_csv && std::fclose(pl.seam_csv) != 0) die("run: cannot write --seam-out " + o.seam_out, 1);
  if (ts.vertices == 0)
    std::fprintf(stderr, "seamstream: warning: --seam: no T-joint in %llu profiles: no seam vertices sent\n",
                 static_cast<unsigned long long>(profiles));
  return j;
}

// --threads N > 1: the split's own counters; scanlines it refused (longer than a lane's input) said on stderr.
nlohmann::json split_json(const LivePipeline& pl) {
  const ss::SplitSimplifier& sp = pl.split->split();
  if (sp.lines_refused() != 0)
    std::fprintf(stderr, "seamstream: warning: --threads: %llu profiles (%llu points) were longer than a lane's input and dropped\n",
                 static_cast<unsigned long long>(sp.lines_refused()), static_cast<unsigned long long>(sp.points_refused()));
  nlohmann::json lanes = nlohmann::json::array();
  for (std::uint32_t i = 0; i < sp.lanes(); ++i)
    lanes.push_back({{"points_in", sp.stats(i).points_in}, {"kept", sp.stats(i).kept_flat + sp.stats(i).kept_steep}, {"busy_s", pl.split->lane_seconds(i)}});
  return {{"threads", {{"lanes", lanes}, {"lines_refused", sp.lines_refused()}, {"points_refused", sp.points_refused()},
                       {"stage_thread_busy_s", pl.split->main_seconds()}, {"threads_started", pl.split->threads_started()}}}};
}

int run(const RunOptions& o) {
  const std::string& src = o.listen.source;
  refuse_outputs_over_inputs("run", {{"--source", source_file(src)}, {"--key", o.key}, {"--transform", o.transform}, {"--state", o.state}},
                             {{"--out", o.out}, {"--raw-out", o.raw_out}, {"--seam-out", o.seam_out}});
  if (src.rfind("file:", 0) == 0) return run_file(o);
  if (o.threads > 1 && !o.sink.empty())
    die("--threads " + std::to_string(o.threads) + " does not go with --sink yet (the encoder runs on one thread): use --threads 1");
  ss::Config cfg = o.stage.config();
  if (o.budget_bps > 0) {
    // A link budget is hard: the weld first, and below one point per cell the plate may thin out.
    cfg.flat_share = kLinkFlatShare;
    cfg.cell_floor = false;
  }
  LivePipeline pl;
  std::string err;
  ss::Budget bud;
  // The feature mode's line rings hold 13 lines of max_scanline points a sensor: profiles of up to
  // 8,192 points (longer ones are cut there, counted as oversize) keep them at 16 MB.
  if (cfg.mode == ss::Mode::kFeature) bud.max_scanline = 8192;
  if (ss::Simplifier::required_bytes(cfg, bud) == 0)
    die("invalid budget (zero capacity, travel_slabs not a power of two, or points_per_cell > window_points)");
  if (!o.out.empty()) {
    pl.writer = ss::io::CloudWriter::create(o.out, {{"intensity", {'F', 4}, 0}, {"tag", {'U', 4}, 4}}, &err);
    if (!pl.writer) die(err, 1);
  }
  if (!o.raw_out.empty()) {
    // The decoded cloud as it reached the core, one scanline property per line (simplify reads it back).
    pl.raw = ss::io::CloudWriter::create(o.raw_out, {{"intensity", {'F', 4}, 0}, {"tag", {'U', 4}, 4}, {"scanline", {'U', 4}, 8}},
                                         &err, false);
    if (!pl.raw) die(err, 1);
  }
  RobotLink link;
  open_link(o, pl, link);
  if (!o.transform.empty()) pl.xf = read_transform(o.transform, "run");
  if (o.seam || !o.seam_out.empty()) open_seam(o, pl);
  if (o.threads > 1) make_split_pipeline(o, cfg, bud, pl);
  else make_pipeline(o, cfg, bud, link, pl);
  std::unique_ptr<RobotRun> robot;
  if (!o.robot.spec.empty()) {
    if (!pl.seam) die("--robot needs --seam: the correction follows the seam");
    robot = std::make_unique<RobotRun>(o.robot);
    pl.vertex_consumers.push_back([r = robot.get()](const ss::seam::SeamVertex& v) { r->vertex(v); });
  }

  Reassembly r;
  r.cfg.deliver_incomplete = o.deliver_incomplete;
  r.mem.resize(pr::Reassembler::required_bytes(r.cfg) + 16);
  if (!o.scanner.empty() && !dr::parse_endpoint(o.scanner, &r.scanner, &err)) die("--scanner: " + err);
  catch_signals();
  nlohmann::json extra;
  const SourceAdapter* source = find_source(src);
  if (source == nullptr) die("--source: '" + src + "' is not " + source_forms() + " or file:CLOUD");
  extra = source->run(src.substr(std::strlen(source->prefix)), SourceContext{o, r, pl});
  pl.flush();
  if (pl.split) extra.update(split_json(pl));
  if (pl.seam) extra["seam"] = close_seam(o, pl);
  if (robot) extra["robot"] = robot->finish();
  if (link.enc) extra["sink"] = close_link(link, pl);
  if (pl.failed) die(pl.err, 1);
  if (pl.writer && !pl.writer->close(&err)) die(err, 1);
  if (pl.raw && !pl.raw->close(&err)) die(err, 1);
  const ss::Stats stats = pl.stage_stats();
  if (!stats.balanced()) die("internal error: the counters do not add up", 3);
  // A stream's travel axis is not detected (the core needs it before the first scanline): a scan
  // that does not advance along it loses points as late, and the user must hear it.
  warn_on_loss(stats, src,
               std::string("with the scanner taken to move along ") + "xyz"[cfg.travel_axis] +
                   "; give the axis it moves along with --travel-axis x|y|z; a sensor that does not travel (a spinning lidar, a "
                   "camera frame) is better recorded with --raw-out FILE and reduced by `seamstream simplify FILE OUT --slice-mm S`");
  warn_on_target(stats, cfg.target_keep, src);
  warn_on_full_cells(stats, pl.stage_derived().cell_mm, bud.points_per_cell, src, "try a smaller --cell-mm");
  if (pl.split) extra.update(pl.filter->stats());
  else if (const ss::filter::StreamFilter* f = pl.pipe->stream_filter()) extra.update(stream_filter_json(f->stats()));
  if (o.stats) print_stats_json(stdout, stats, pl.stage_derived(), cfg, pl.stage_seconds(), pl.stage_bytes(), extra);
  return 0;
}
}  // namespace

Command add_run(CLI::App& app) {
  auto o = std::make_shared<RunOptions>();
  CLI::App* c = app.add_subcommand("run", "live (udp://), replayed (pcap:) or file (file:) input through the pipeline");
  add_listen_options(c, &o->listen,
                     "udp://ADDR:PORT, usb:VID:PID[,serial=S] (a USB profiler), pcap:FILE, usbcap:FILE (a USB dump), frames:DIR[?calib=FILE] (camera frames), "
                     "v4l2:/dev/videoN?calib=FILE[&format=GREY] (a camera) or file:CLOUD");
  add_stage_options(c, &o->stage);
  o->stage.travel_axis_opt->description("axis the scanner moves along (default: x; detected from the cloud for file:)");
  add_stream_filter_options(c, &o->filt);
  c->add_option("--out", o->out, "the reduced cloud (.ply or .pcd)");
  c->add_option("--raw-out", o->raw_out, "every decoded point as it reached the core (.ply or .pcd; every source but file:, which is its own raw cloud)");
  c->add_option("--threads", o->threads, "threads for the reduction, scanlines split by sensor (as simplify --threads); a live source's seam is not split (--seam-thread says where it runs); not with --sink yet")
      ->check(CLI::Range(1u, 16u))->capture_default_str();
  c->add_flag("--stats", o->stats, "the counters (the driver's too) as JSON on stdout");
  c->add_flag("--quiet", o->quiet, "no progress line");
  c->add_option("--speed", o->speed, "replay pace, times the recorded timing; 0: as fast as possible")
      ->check(zero_or_within(0.001, 1000))->capture_default_str();
  c->add_option("--scanner", o->scanner, "IP:PORT: accept SSPF datagrams from this source only");
  c->add_flag("--deliver-incomplete", o->deliver_incomplete, "pass on profiles with fragments missing (counted)");
  c->add_option("--ring", o->ring, "profiles between the receiving and the simplifying thread (rounded up to a power of 2)")
      ->check(within(2, 1 << 20, true))->capture_default_str();
  c->add_option("--ring-points", o->ring_points, "largest profile the ring carries")->check(within(16, 65536, true))
      ->capture_default_str();
  c->add_option("--sink", o->sink, "udp://HOST:PORT or can:IFACE[,fd]: send the reduced cloud to the robot");
  c->add_option("--key", o->key, "the link's pre-shared key file (seamstream keygen); --sink needs it or --insecure");
  c->add_option("--state", o->state, "the sender's start counter (default KEY.tx-state beside the key)");
  c->add_flag("--insecure", o->insecure, "send unauthenticated frames (anyone on the link can forge or replay them)");
  c->add_option("--budget-bps", o->budget_bps, "never more than N bit/s on the link (default: no budget)")
      ->check(within(1000, 1e10));
  c->add_option("--frame-bytes", o->frame_bytes, "largest robot-link frame (default 1024 on CAN, 1400 on UDP)")
      ->check(within(96, 65507, true));
  c->add_option("--quantum-mm", o->quantum_mm, "coordinate step of the robot-link frames")->check(within(0.000001, 1))
      ->capture_default_str();
  c->add_option("--frame-coding", o->frame_coding, "cloud frames packed (range-coded along the scanlines, about half the bytes) "
                "or varint (for a robot whose decoder predates seamstream 0.4)")
      ->check(CLI::IsMember({"packed", "varint"}))->capture_default_str();
  c->add_option("--queue", o->queue, "frames the sink holds before the oldest goes")->check(within(1, 65536, true))
      ->capture_default_str();
  c->add_flag("--seam", o->seam, "extract the weld seam from the raw profiles: seam frames to the robot, before the cloud's");
  c->add_option("--seam-thread", o->seam_thread, "on: a live source's seam (without --sink) on a thread of its own beside the stage "
                "thread; off: on the stage thread, ahead of the reduction (the same vertices either way); auto: on with 4 or "
                "more hardware threads (on 2 the sender or other work takes what a third thread would need)")
      ->check(CLI::IsMember({"on", "off", "auto"}))->capture_default_str();
  c->add_option("--seam-out", o->seam_out, "FILE.csv: the seam vertices (docs/seam.md); implies --seam");
  c->add_option("--transform", o->transform, "FILE: a 4 x 4 rigid transform (row-major), the hand-eye result: the reduced cloud and "
                "the seam leave in the robot's base frame");
  c->add_option("--seam-step-mm", o->seam_tc.step_mm, "a seam vertex every this much travel and side")->check(within(0.01, 1000))
      ->capture_default_str();
  add_robot_options(c, &o->robot);
  return {c, [o] {
            if (o->listen.source.rfind("file:", 0) == 0 && !o->robot.spec.empty()) {
              if (!o->seam) die("--robot needs --seam: the correction follows the seam");
              if (!o->seam_out.empty() || !o->out.empty() || !o->sink.empty())
                die("run --source file: --robot serves the robot from the file's seam: --seam-out, --out and --sink go without --robot (or use 'seamstream seam')");
            } else if ((o->seam || !o->seam_out.empty() || !o->transform.empty()) && o->listen.source.rfind("file:", 0) == 0)
              die("--seam, --seam-out and --transform go with live and replayed sources; for a file use 'seamstream seam'");
            return run(*o);
          }};
}

}  // namespace cli
