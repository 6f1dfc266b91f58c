// The frames: source of `seamstream run` (run_sources.hpp).
#include "run_sources.hpp"
#include <fstream>
#include <map>

#include "camera_common.hpp"
#include "pgm.hpp"
#include "seamstream/drivers/calib_io.hpp"

namespace cli {

namespace {

// Camera frames (PGM) of a line-laser profiler, in name order, one scanline a frame
// (drivers::FrameProfiler), the travel from the calibration (drivers::FrameTravel).
nlohmann::json replay_frames(const std::string& spec, LivePipeline& pl) {
  const CameraSpec cs = camera_spec("frames:", spec, false);
  std::string err;
  dr::Calibration cal;
  if (!dr::read_calibration(cs.calib, &cal, &err)) die(err, 1);
  if (!cal.warning.empty()) std::fprintf(stderr, "seamstream: warning: %s: %s\n", cs.calib.c_str(), cal.warning.c_str());
  const std::vector<std::string> names = pgm_files(cs.path);
  if (names.empty()) die("--source frames:" + cs.path + ": no .pgm frames there", 1);
  // A recording (record --source v4l2:) says where its frames sit on the sensor, and each
  // frame's sequence number and timestamp.
  std::uint32_t origin[2] = {0, 0};
  std::map<std::string, std::pair<std::uint32_t, std::uint64_t>> when;
  std::ifstream index(cs.path + "/frames.csv");
  std::string line;
  while (index && std::getline(index, line)) {
    if (line.rfind("# origin ", 0) == 0) {
      if (std::sscanf(line.c_str(), "# origin %u %u", &origin[0], &origin[1]) != 2)
        die(cs.path + "/frames.csv: '" + line + "' is not '# origin X Y'", 1);
      continue;
    }
    char name[256];
    unsigned seq;
    unsigned long long ts;
    if (std::sscanf(line.c_str(), "%255[^,],%u,%llu", name, &seq, &ts) == 3) when[cs.path + "/" + name] = {seq, ts};
  }
  dr::FrameTravel travel(cal);
  if (travel.needs_timestamps() && when.empty())
    die(cs.calib + ": travel_speed_mm_s needs the frames' timestamps, and " + cs.path + " has no frames.csv", 1);
  std::unique_ptr<dr::FrameProfiler> fp;
  for (std::size_t k = 0; k < names.size() && !g_stop; ++k) {
    const Pgm f = read_pgm(names[k]);
    if (!dr::check_frame_size(cal, f.width, f.height, origin[0], origin[1], &err)) die(names[k] + ": " + err + " (" + cs.calib + ")", 1);
    if (!fp) {
      fp = std::make_unique<dr::FrameProfiler>(cal, std::max<std::uint32_t>(f.width, 1));
      fp->set_origin(origin[0], origin[1]);
      fp->set_line_choice(cs.line);
    }
    const std::uint8_t bpp = f.maxval > 255 ? 2 : 1;
    const ss::optics::Image img{f.data.data(), f.width, f.height, std::size_t{f.width} * bpp, bpp, 1};
    const auto w = when.find(names[k]);
    const std::uint32_t seq = w != when.end() ? w->second.first : static_cast<std::uint32_t>(k);
    const std::uint64_t ts = w != when.end() ? w->second.second : 0;
    pl.push(fp->profile(img, seq, ts, travel.at(seq, ts), f.maxval));
    if (pl.failed) die(pl.err, 1);
  }
  return {{"frames", camera_json(*fp, names.size(), cs.calib)}};
}

}  // namespace

extern const SourceAdapter kFramesSource{"frames:", "frames:DIR", [](const std::string& spec, const SourceContext& c) {
  return replay_frames(spec, c.pl);
}};

}  // namespace cli
