// --source gige:ADDRESS|NAME[?...], u3v:NAME[?...] (genicam: either): a GenICam camera or 3-D
// profiler through Aravis (drivers/genicam, docs/genicam.md), for `run` and `record`.
#pragma once

#include <cstdint>
#include <functional>
#include <string>

#include <nlohmann/json.hpp>

#include "net_common.hpp"

namespace cli {

/// True for a gige:, u3v: or genicam: source.
bool is_genicam_source(const std::string& source);
/// `run`: frames through the laser-line path (Mono formats, the calibration YAML as v4l2:'s), or each
/// row of a Coord3D_C16 / ABC32f frame as one profile; push(l) takes each scanline and returns false
/// to stop. Returns the counters for --stats ({"frames": {...}, "genicam": {...}}); losses said on stderr.
nlohmann::json run_genicam(const ListenOptions& listen, const std::function<bool(const seamstream::Scanline&)>& push);
/// `record --source gige:...`: the frames into DIR as `frames:` replays them (PGM, frames.csv with the
/// device timestamps and frame ids, calib.yml); count frames written (0: no limit); stats: JSON counters.
int record_genicam(const ListenOptions& listen, const std::string& out, std::uint64_t count, bool stats);

}  // namespace cli
