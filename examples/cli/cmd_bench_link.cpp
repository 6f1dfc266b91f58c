// seamstream bench-link: the simulated scan over a modelled link of a budget (scan time).
#include "net_common.hpp"

#include <array>
#include <map>

#include "seamstream/pipeline/pipeline.hpp"

namespace cli {

namespace {
struct LinkRun {
  double budget_Bps = 0;        // wire bytes per second; 0: unconstrained
  unsigned tx_dl = 8;           // CAN frame size; 0: UDP (wire bytes = frame + 28 + 14 + 4 + 20)
  std::size_t frame_bytes = 1024;
  pr::frame::Coding coding = pr::frame::Coding::kPacked;
  double profile_rate = 1000;
  ss::SimConfig sc;

  struct Result {
    std::uint64_t points_in = 0, kept = 0, delivered = 0, weld_in = 0, weld_delivered = 0, frames = 0, dropped = 0;
    double wire_bytes = 0, duration_s = 0, peak_1s = 0;
  };

  // The encoder's frames on a bounded queue in front of the modelled link.
  struct Ctx {
    LinkRun* run;
    Result* res;
    pr::LinkController ctl{0};
    // The weld points handed to the encoder, by quantized position: a packed frame orders its
    // points by scanline, so a frame's weld points are found by decoding it.
    std::map<std::array<std::int64_t, 3>, std::uint32_t> weld_at;
    pr::frame::Receiver rx;
    std::size_t frame_weld = 0;
    struct Q {
      double wire;
      std::size_t points, weld;
    };
    std::array<Q, 64> slots{};
    ss::Ring<Q> queue{slots.data(), slots.size()};  // bounded: when full the oldest frame goes
    double t_free = 0, queued_wire = 0;
    dr::WindowLimiter limiter{0};

    static void on_frame(void* c, const std::uint8_t* f, std::size_t n) {
      auto* x = static_cast<Ctx*>(c);
      pr::frame::FrameHeader h;
      (void)pr::frame::peek(f, n, &h);
      x->frame_weld = 0;
      (void)x->rx.receive(f, n);
      const std::size_t weld = x->frame_weld;
      const double wire = x->run->tx_dl ? pr::isotp_wire_bytes(n, x->run->tx_dl) : static_cast<double>(n + 66);
      x->ctl.output(n, h.points);
      if (x->queue.full()) x->queued_wire -= x->queue.peek()->wire;
      if (x->queue.push_overwrite({wire, h.points, weld})) ++x->res->dropped;
      x->queued_wire += wire;
      ++x->res->frames;
    }
    // A finished cell's points, before the pipeline's encoder takes them.
    static void on_emit(void* c, const ss::Point* p, std::size_t n, const ss::CellInfo&) {
      auto* x = static_cast<Ctx*>(c);
      x->res->kept += n;
      for (std::size_t i = 0; i < n; ++i)
        if (ss::sim_label(p[i].tag) == ss::SimLabel::kWeld) ++x->weld_at[quantized(p[i])];
    }
    static std::array<std::int64_t, 3> quantized(const ss::Point& p) {  // the frames' 0.01 mm
      return {static_cast<std::int64_t>(std::nearbyint(static_cast<double>(p.x_mm) * 100.0)), static_cast<std::int64_t>(std::nearbyint(static_cast<double>(p.y_mm) * 100.0)),
              static_cast<std::int64_t>(std::nearbyint(static_cast<double>(p.z_mm) * 100.0))};
    }
    static void on_points(void* c, const pr::frame::FrameHeader&, const ss::Point* p, std::size_t n, ss::PointClass) {
      auto* x = static_cast<Ctx*>(c);
      for (std::size_t i = 0; i < n; ++i) {
        const auto it = x->weld_at.find(quantized(p[i]));
        if (it == x->weld_at.end()) continue;
        ++x->frame_weld;
        if (--it->second == 0) x->weld_at.erase(it);
      }
    }
    // The link as the sink drives it: a frame goes when the last second's bytes plus its own stay
    // within the budget (the one-second window of drivers/frame_sink.hpp).
    void pump(double t) {
      const double budget = run->budget_Bps;
      while (const Q* head = queue.peek()) {
        const Q& q = *head;
        const auto now = static_cast<std::uint64_t>(t * 1e9);
        if (budget > 0 && !limiter.allows(now, static_cast<std::size_t>(q.wire + 0.5))) break;
        limiter.sent(now, static_cast<std::size_t>(q.wire + 0.5));
        t_free = t + (budget > 0 ? q.wire / budget : 0.0);  // when its last bit is on the wire
        res->wire_bytes += q.wire;
        res->delivered += q.points;
        res->weld_delivered += q.weld;
        queued_wire -= q.wire;
        (void)queue.pop();
      }
    }
  };

  Result go() {
    Result res;
    Ctx ctx{.run = this, .res = &res, .weld_at = {}, .rx = {}, .limiter = dr::WindowLimiter(budget_Bps)};
    ctx.rx.init(nullptr, &Ctx::on_points, &ctx);
    // The controller sees payload bytes; the link is counted in wire bytes (ISO-TP framing, CAN
    // bits): its budget is the payload share of the wire.
    const double payload_share = tx_dl ? 1024.0 / pr::isotp_wire_bytes(1024, tx_dl) : 1400.0 / 1466.0;
    ctx.ctl = pr::LinkController(budget_Bps * payload_share);
    // lib's pipeline: the simplifier and the encoder, its frames to the modelled link.
    ss::pipeline::PipelineConfig pc;
    ss::pipeline::PipelineBudget pb;
    pc.frames = true;
    pc.encoder.max_frame_bytes = frame_bytes;
    pc.encoder.coding = coding;
    if (budget_Bps > 0) {  // as run --budget-bps does
      pc.core.flat_share = kLinkFlatShare;
      pc.core.cell_floor = false;
    }
    const std::size_t need = ss::pipeline::Pipeline::required_bytes(pc, pb);
    if (need == 0) die("bad frame size");
    const std::unique_ptr<unsigned char[]> arena(new unsigned char[need + ss::kArenaAlignment]);  // not zeroed
    ss::pipeline::PipelineHooks hooks;
    hooks.on_points = &Ctx::on_emit;
    hooks.on_frame = &Ctx::on_frame;
    hooks.ctx = &ctx;
    ss::Status st;
    ss::pipeline::Pipeline* pipe =
        ss::pipeline::Pipeline::create(pc, pb, ss::align_up(arena.get(), ss::kArenaAlignment), need, hooks, &st);
    if (pipe == nullptr) die(std::string("configuration rejected: ") + ss::status_name(st));
    ss::Simplifier* s = &pipe->simplifier();
    ss::ProfileSim sim(sc);
    std::vector<ss::Point> buf(sim.max_points());
    ss::Scanline l;
    double t = 0;
    while (sim.next(buf.data(), &l)) {
      t = static_cast<double>(l.header.sequence / sc.sensors) / profile_rate;
      l.header.timestamp_ns = static_cast<std::uint64_t>(t * 1e9);
      for (std::size_t i = 0; i < l.count; ++i) res.weld_in += ss::sim_label(buf[i].tag) == ss::SimLabel::kWeld;
      res.points_in += l.count;
      if (budget_Bps > 0) {
        ctx.ctl.input(l.count, l.header.timestamp_ns);
        ctx.ctl.backlog(static_cast<std::size_t>(ctx.queued_wire));
        s->set_target_keep(ctx.ctl.target());
      }
      (void)pipe->push(l);  // no point queue: never kOutputFull
      ctx.pump(t);
    }
    (void)pipe->flush();  // the last cells and the last frame
    double t_end = t + 1.0 / profile_rate;
    ctx.pump(t_end);
    while (!ctx.queue.empty()) {  // the link drains what is queued, a millisecond at a time
      t_end += 0.001;
      ctx.pump(t_end);
    }
    res.duration_s = std::max(t_end, ctx.t_free);
    res.peak_1s = static_cast<double>(ctx.limiter.peak_window_bytes());
    return res;
  }
};

struct BenchLinkOptions {
  ss::SimConfig sc;
  std::string link = "can";
  double profile_rate = 1000, budget_bps = 500000;
  std::uint32_t frame_bytes = 0;
  std::string frame_coding = "packed";
};

int bench_link(const BenchLinkOptions& o) {
  LinkRun lr;
  lr.sc = o.sc;
  const std::string& link = o.link;
  lr.tx_dl = link == "can" ? 8u : link == "canfd" ? 64u : 0u;
  lr.profile_rate = o.profile_rate;
  lr.coding = o.frame_coding == "varint" ? pr::frame::Coding::kVarint : pr::frame::Coding::kPacked;
  lr.frame_bytes = static_cast<std::size_t>(o.frame_bytes > 0 ? o.frame_bytes : link == "udp" ? 1400 : 1024);
  const double bps = o.budget_bps;
  auto show = [&](const char* name, const LinkRun::Result& r) {
    const nlohmann::json j = {
        {"run", name}, {"link", link}, {"budget_bps", lr.budget_Bps * 8}, {"profile_rate_hz", lr.profile_rate},
        {"scan_seconds", r.duration_s}, {"points_in", r.points_in}, {"kept", r.kept}, {"delivered", r.delivered},
        {"frames", r.frames}, {"dropped_frames", r.dropped},
        {"weld_retention", r.weld_in ? static_cast<double>(r.weld_delivered) / static_cast<double>(r.weld_in) : 0.0},
        {"wire_bps", r.duration_s > 0 ? r.wire_bytes * 8 / r.duration_s : 0.0}, {"peak_bps_in_1s", r.peak_1s * 8}};
    std::printf("%s\n", j.dump().c_str());
  };
  lr.budget_Bps = 0;
  show("unconstrained", lr.go());
  lr.budget_Bps = bps / 8.0;
  show("budget", lr.go());
  return 0;
}
}  // namespace

Command add_bench_link(CLI::App& app) {
  auto o = std::make_shared<BenchLinkOptions>();
  CLI::App* c = app.add_subcommand("bench-link", "the simulated scan over a modelled link of a budget (scan time)");
  add_sim_options(c, &o->sc);
  c->add_option("--link", o->link, "the modelled link")->check(CLI::IsMember({"can", "canfd", "udp"}))->capture_default_str();
  c->add_option("--budget-bps", o->budget_bps, "the link's budget, bit/s")->check(within(1000, 1e10))->capture_default_str();
  c->add_option("--profile-rate", o->profile_rate, "profiles a second (scan time)")->check(within(1, 1e6))->capture_default_str();
  c->add_option("--frame-bytes", o->frame_bytes, "largest robot-link frame (default 1024 on CAN, 1400 on UDP)")
      ->check(within(96, 65507, true));
  c->add_option("--frame-coding", o->frame_coding, "cloud frames packed or varint (as run)")
      ->check(CLI::IsMember({"packed", "varint"}))->capture_default_str();
  return {c, [o] { return bench_link(*o); }};
}

}  // namespace cli
