// seamstream command-line tool: one file per command (cmd_*.cpp), this one dispatches.
// Run `seamstream help` for the commands and their options.
#include <csignal>
#include <cstdio>
#include <string>
#include <vector>

#include "cli_common.hpp"

using namespace cli;

namespace {

const char* kUsage = R"(seamstream - scanner-side point cloud simplification for T-profile weld seams

usage:
  seamstream simplify IN OUT [options]   reduce a cloud file (PLY ascii/binary, PCD ascii/binary/
                                         binary_compressed, XYZ text) to OUT (binary PLY, or PCD
                                         when OUT ends in .pcd)
  seamstream seam IN [--out seam.csv] [--seam-step-mm S] [--stats] [--transform FILE]
                                         the weld seam of a cloud (a scan, or one simplify reduced):
                                         root, toes, legs, torch direction every S mm a side, as CSV
                                         (docs/seam.md)
  seamstream filter IN OUT [--pass-through AXIS:MIN:MAX]... [--sor K:MULT] [--voxel LEAF[:nearest]] [--units mm|m] [--stats]
                                         paper 003's filters on a whole cloud, as PCL's: pass-through,
                                         statistical outlier removal, voxel grid (docs/filters.md)
  seamstream register SOURCE TARGET [--method icp|point-to-plane|sac-ia+icp] [--out T.txt] [--stats]
                                         the rigid transform taking SOURCE onto TARGET: ISS + FPFH +
                                         SAC-IA, then ICP (docs/registration.md)
  seamstream inspect SCAN --nominal tprofile:KEY=VALUE,... --out dev.ply --report r.json [--picture P.png]
                                         a scan against the drawn plate: deviations, dimensions
                                         (docs/inspection.md)
  seamstream sim OUT.ply [--truth-seam FILE.csv] [sim options]
                                         write a simulated T-profile scan (label, sensor, profile
                                         properties per point), and its true seam
  seamstream sim --frames DIR [--frame-width W --frame-height H] [sim options]
                                         the simulated scan as camera frames of a line-laser
                                         profiler (PGM), with calib.yml and the truth (docs/camera.md)
  seamstream sim --udp HOST:PORT --rate HZ [--encoding int16|xyz] [--loops N] [--intensity] [sim options]
                                         the scanner emulator: the simulated scan as SSPF packets
                                         at a real-time profile rate (per sensor)
  seamstream record --source udp://ADDR:PORT --out FILE.pcap [--seconds S] [--count N] [--idle-ms MS]
                                         record datagrams into a classic pcap file
  seamstream record --source v4l2:DEV|gige:ADDR|u3v:NAME[?calib=FILE&...] --out DIR [--count N] [--stats]
                                         camera frames into a directory frames:DIR replays
  seamstream usb-list [--device VID:PID]  the USB profilers attached and their descriptions
  seamstream genicam-list                the GigE Vision / USB3 Vision cameras Aravis finds (docs/genicam.md)
  seamstream run --source udp://ADDR:PORT | usb:VID:PID[,serial=S] | pcap:FILE | frames:DIR | v4l2:/dev/videoN?calib=FILE | gige:ADDR|u3v:NAME[?calib=FILE&...] | file:CLOUD
                 [--out FILE.ply] [--raw-out FILE.ply] [--stats]
                 [--speed X] [--seconds S] [--idle-ms MS] [--scanner IP:PORT] [--deliver-incomplete]
                                         live, replayed (paced at X times the recorded timing, 0 for
                                         as fast as possible) or file input through the pipeline;
                                         --stats adds the driver's counters; VLP-16 data packets
                                         (port 2368) in a pcap are decoded too
                 [--sink udp://HOST:PORT|can:IFACE[,fd] --key FILE|--insecure [--budget-bps N] [--frame-bytes N]]
                                         send the reduced cloud to the robot (SSRF frames, CRC-32C,
                                         SecOC-style MAC with --key, never more than N bit/s)
  seamstream receive --source udp://ADDR:PORT --key FILE|--insecure [--out FILE.ply] [--stats] [--idle-ms MS]
                                         the robot side: frames checked, authenticated, decoded
  seamstream keygen FILE [--force]       a fresh 32-byte pre-shared key (hex, mode 0600)
  seamstream bench-link [--budget-bps N] [--link can|canfd|udp] [--profile-rate HZ] [sim options]
                                         the simulated scan over a modelled link of that budget
                                         (scan time): what the robot receives, weld retention
  seamstream demo [sim options]          stream the simulated default scan through the pipeline,
                                         print its figures and the five-method comparison
  seamstream table2 [--error] [--target-keep F] [sim options]
                                         the paper's Table 2 on the simulator, as a table
  seamstream bench-memory [--scale N]    stream a scan N times the default length without storing
                                         it and print the peak RSS
  seamstream laser-line FRAME.pgm [--method cog|br4|gauss] [--min-peak N] [--out line.csv] [--repeat N] [--stats]
                                         the laser stripe's sub-pixel row per column of a camera
                                         frame, as CSV (col,row,peak,width,valid,flags)
  seamstream calibrate-plane --calib CAM.yml --target DIR:HEIGHT_MM ... [--out CALIB.yml]
                                         the laser plane from frames of a flat target at 3+ heights
  seamstream bench-line                  the line estimators' sub-pixel bias and RMS on synthetic
                                         stripes (width, noise, clipping, a reflection)
  seamstream help
  seamstream COMMAND --help              the command's options, each with its range and default

simplify options:
  --mode octree|bbox|random|gravity|curvature|feature   method (default octree, paper 000's;
                     feature: paper 002's edge, valley-ridge and potential feature points kept)
  --cell-mm F        cell side d0 (default: derived from the point spacing)
  --sub-mm F         sub-cube side s of the gravity centres (default: derived per cell)
  --flat-keep F      random keep rate in flat cells (default 0.5)
  --steep-keep F     fraction a steep cell keeps when --sub-mm is not given (default 0.9)
  --flat-stream      octree: a cell whose cell behind finished flat stores only a share of its
                     points, checked at its finish (docs/algorithm.md, "Flat cells on the fly")
  --flat-stream-slack F   that share: F x what the cell behind kept a point (default 4)
  --flat-stream-screen    --flat-stream: re-check a predicted-flat cell by a plane screen instead
                     of the fit, one in four of a column fitted (Config::flat_stream_screen)
  --threshold F      curvature threshold factor (default 1.0)
  --threshold-mode auto|mean   reference: 4.5 x running median (auto) or the running mean (paper)
  --dilate cross|full|none     neighbours a steep cell makes steep: 8 in its cross-section
                     (default), all 26, or none (the paper's per-cell classification)
  --target-keep F    adapt the rates so the kept fraction converges on F
  --no-floor         let a flat cell asked for no point keep none (the paper's random sampling);
                     by default every cell that received points keeps at least one (no holes)
  --feature-reach-mm F, --feature-edge-sigma F, --feature-ridge F, --feature-potential F
                     --mode feature: the neighbourhood reach (default derived), and the paper's
                     edge (2), valley-ridge C_T (3) and potential T_g (0.5) thresholds
  --feature-flat-share F
                     --mode feature with a target: the share of it the non-feature points are
                     guaranteed (0.5; less keeps more of the weld zone for more surface error)
  --seed N           seed of the random sampling (default 1)
  --travel-axis x|y|z  axis the scanner moves along (default x)
  --slice-mm F       slice thickness when the file has no scanlines (default: about sqrt(N) slices)
  --units mm|m       length unit of the file (default mm; PCL's sample data is in metres). The
                     core works in mm; OUT is written back in the file's unit
  --stats            print one JSON object with the counters on stdout
  --picture FILE.png write a top view of the kept points (blue flat, red steep)
  --quiet            no progress line

sim options:
  --length-mm --flange-width-mm --flange-thickness-mm --web-height-mm --web-thickness-mm --weld-leg-mm
  --convexity-mm --step-mm
  --points-per-profile N --sensors 1|2 --noise-mm --dropout --outlier --tilt-deg --warp-mm
  --sensor-tilt-deg --standoff-mm --seed N
  --root-gap-mm --tack-every-mm --tack-length-mm --tack-leg-mm --spatter-per-m --mirror-returns (weld seam cases)
)";

}  // namespace

int main(int argc, char** argv) {
  // A file size limit (or a full disk) is an error to report, not a signal that kills silently.
  std::signal(SIGXFSZ, SIG_IGN);
  if (argc < 2) {
    std::fputs(kUsage, stderr);
    return 2;
  }
  const std::string first = argv[1];
  if (first == "help" || first == "--help" || first == "-h") {
    std::fputs(kUsage, stdout);
    return 0;
  }
  CLI::App app{"seamstream - scanner-side point cloud simplification for T-profile weld seams", "seamstream"};
  app.require_subcommand(1, 1);
  std::vector<Command> cmds = {add_simplify(app), add_run(app),   add_record(app), add_receive(app),
                               add_keygen(app),   add_bench_link(app), add_sim(app), add_demo(app),
                               add_table2(app),   add_bench_memory(app), add_laser_line(app),
                               add_bench_line(app), add_calibrate_plane(app), add_usb_list(app), add_genicam_list(app), add_seam(app), add_filter(app), add_register(app), add_inspect(app)};
  bool known = false;
  for (const Command& c : cmds) known = known || c.app->get_name() == first;
  if (!known) die("unknown command '" + first + "' (see 'seamstream help')");
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    // One line naming the option and its range, and exit 2 (the command's --help has the rest).
    die(std::string(e.what()) + " (see 'seamstream " + first + " --help')");
  }
  for (const Command& c : cmds)
    if (c.app->parsed()) return c.run();
  die("no command given (see 'seamstream help')");
}
