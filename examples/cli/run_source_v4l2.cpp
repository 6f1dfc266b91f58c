// The v4l2: source of `seamstream run` (run_sources.hpp).
#include "run_sources.hpp"
#include "camera_common.hpp"
#include "seamstream/drivers/calib_io.hpp"
#include "seamstream/drivers/v4l2_capture.hpp"

namespace cli {

namespace {

// A V4L2 camera, live: frames until --seconds, --idle-ms without a frame, Ctrl-C, or the end of
// the stream (unplugged: said, exit 1 after the files are written).
nlohmann::json capture_v4l2(const RunOptions& o, const std::string& spec, LivePipeline& pl) {
  const CameraSpec cs = camera_spec("v4l2:", spec, true);
  std::string err;
  dr::Calibration cal;
  if (!dr::read_calibration(cs.calib, &cal, &err)) die(err, 1);
  auto cam = open_camera(cs);
  const dr::V4l2Setup& su = cam->setup();
  if (!cal.warning.empty()) std::fprintf(stderr, "seamstream: warning: %s: %s\n", cs.calib.c_str(), cal.warning.c_str());
  if (!dr::check_frame_size(cal, cam->width(), cam->height(), su.origin_x, su.origin_y, &err))
    die("v4l2:" + cs.path + ": " + err + " (" + cs.calib + ")", 1);
  dr::FrameProfiler fp(cal, cam->width());
  fp.set_origin(su.origin_x, su.origin_y);
  fp.set_line_choice(cs.line);
  struct Ctx {
    dr::FrameProfiler* fp;
    LivePipeline* pl;
    std::uint32_t max;
    dr::FrameTravel travel;
  } ctx{&fp, &pl, cam->max_value(), dr::FrameTravel(cal)};
  std::string end;
  listen_loop(o.listen, [&] {
    return cam->next(100, [](void* c, const ss::optics::Image& img, std::uint32_t seq, std::uint64_t ts) {
      auto* x = static_cast<Ctx*>(c);
      x->pl->push(x->fp->profile(img, seq, ts, x->travel.at(seq, ts), x->max));
    }, &ctx, &end);
  });
  const auto& vs = cam->stats();
  if (!end.empty()) std::fprintf(stderr, "seamstream: warning: v4l2:%s: %s\n", cs.path.c_str(), end.c_str());
  if (vs.dropped + vs.error_flagged != 0)
    std::fprintf(stderr, "seamstream: warning: v4l2:%s: %llu frames dropped by the camera, %llu flagged as errors\n",
                 cs.path.c_str(), static_cast<unsigned long long>(vs.dropped), static_cast<unsigned long long>(vs.error_flagged));
  nlohmann::json j = camera_json(fp, vs.frames, cs.calib);
  j["v4l2"] = {{"error_flagged", vs.error_flagged}, {"dropped", vs.dropped}, {"timeouts", vs.timeouts},
               {"restarts", vs.restarts}, {"ended", end}, {"crop", su.crop}, {"origin", {su.origin_x, su.origin_y}},
               {"fps", su.fps}, {"memory", su.memory}, {"notes", su.notes}};
  return {{"frames", j}};
}

}  // namespace

extern const SourceAdapter kV4l2Source{"v4l2:", "v4l2:DEVICE", [](const std::string& spec, const SourceContext& c) {
  return capture_v4l2(c.o, spec, c.pl);
}};

}  // namespace cli
