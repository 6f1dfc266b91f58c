// Host-side harness: owns an arena and a Simplifier, collects what it emits, runs the paper's
// method comparison (Table 2). Used by the CLI, the tests and the benchmarks. Allocates.
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "seamstream/host/metrics.hpp"
#include "seamstream/host/sim.hpp"
#include "seamstream/simplifier.hpp"

namespace seamstream {

class Harness {
 public:
  /// Owns an arena of the right size and a Simplifier in it. Null (and *err set) when the config or
  /// budget is rejected. With `emit`, finished cells go to the caller's callback instead of `kept`.
  static std::unique_ptr<Harness> make(const Config& cfg, const Budget& budget, std::string* err,
                                       EmitFn emit = nullptr, void* emit_ctx = nullptr);

  Simplifier& stage() { return *stage_; }
  const Simplifier& stage() const { return *stage_; }

  /// Kept points and their cell class, in emission order (when collect is on).
  std::vector<Point> kept;
  std::vector<std::uint8_t> kept_class;
  bool collect = true;
  std::uint64_t emitted = 0;
  std::uint64_t emitted_weld = 0;  ///< emitted points whose tag carries the simulator's weld label

 private:
  static void on_emit(void* ctx, const Point* pts, std::size_t n, const CellInfo& cell);
  std::unique_ptr<unsigned char[]> raw_;
  Simplifier* stage_ = nullptr;
};

/// One row of the paper's Table 2.
struct MethodResult {
  Mode mode;
  std::size_t slots = 0;       ///< scanline slots streamed, 'no data' (NaN) included
  std::size_t points_in = 0;   ///< measured points (slots less NaN)
  std::size_t points_out = 0;
  double reduction_rate = 0;   ///< remaining / measured total
  Retention weld;              ///< weld-zone retention
  GeometricError error;        ///< from every measured point
  GeometricError error_surface;  ///< from every measured point but the simulator's outliers
  double seconds = 0;          ///< pipeline alone
  Stats stats;
  Derived derived;
};

/// Streams a simulated scan through one method at a target keep rate, in memory.
/// When `with_error` the geometric error is computed too (slower: nearest-neighbour search).
MethodResult run_method_on_sim(const SimConfig& sim, Mode mode, float target_keep, bool with_error,
                               std::uint64_t seed = 1);

/// The same with any configuration.
MethodResult run_config_on_sim(const SimConfig& sim, const Config& cfg, bool with_error);

/// A default budget that fits a simulated scan of this configuration.
Budget budget_for_sim(const SimConfig& sim);

}  // namespace seamstream
