# lib/: the embedded core, one folder per stage (see docs/algorithm.md, "Where the code lives").
#   core/      vocabulary (Point, Scanline, Status), arena carving, CRC-32C, the seeded generator
#   window/    octree codes and the live cell window (table, slabs, age FIFO)
#   calibrate/ cell size from the first scanlines (spacing, travel step, range noise)
#   classify/  per-cell quadric fit and the adaptive curvature threshold
#   feature/   paper 002: edge, valley-ridge and potential feature points over scan neighbourhoods
#   reduce/    the samplers (random, sub-cube gravity/box) and the keep-rate controller
#   proto/in/  what comes in: SSPF profiles and their reassembly, the VLP-16, the USB byte stream, ingest
#   proto/out/ what goes out: SSRF frames, the packed cloud coder, ISO-TP, the link's authentication
#   optics/    camera + line-laser profilers: the stripe's sub-pixel row per column, triangulation
#   filter/    paper 003's filters in the stream: pass-through limits, outliers on the scan grid
#   seam/      the weld seam: the T-joint in each profile (plate lines, root, toes, legs), the seam along travel;
#              seam/vertex.hpp the vertex it hands on (plain data: the wire formats depend on no algorithm)
#   simplifier.cpp: the one place that orchestrates the stages
#   pipeline/  the scanner side composed once: stream filter, simplifier, seam stage, encoder, point and frame queues
#   host/      simulator, metrics, harness: never compiled for bare metal
# Pure C++, no OS calls, no heap after init, no exceptions, no RTTI.
add_library(seamstream_core STATIC
  src/core/crc32c.cpp
  src/core/rng.cpp
  src/core/status.cpp
  src/window/cell_window.cpp
  src/calibrate/calibration.cpp
  src/calibrate/travel_axis.cpp
  src/classify/curvature.cpp
  src/classify/cell_curvature.cpp
  src/classify/neighbourhood.cpp
  src/classify/threshold.cpp
  src/feature/feature_scan.cpp
  src/reduce/random_sampler.cpp
  src/reduce/stratified_sampler.cpp
  src/reduce/subcube_reducer.cpp
  src/reduce/rate_control.cpp
  src/simplifier.cpp
  src/split_simplifier.cpp
  src/proto/in/profile.cpp
  src/proto/in/reassembler.cpp
  src/proto/in/vlp16.cpp
  src/proto/in/ingest.cpp
  src/proto/out/frame.cpp
  src/proto/out/packed.cpp
  src/proto/out/isotp.cpp
  src/proto/out/link.cpp
  src/proto/in/usb_stream.cpp
  src/optics/laser_line.cpp
  src/optics/camera.cpp
  src/optics/frame_profiler.cpp
  src/seam/joint.cpp
  src/seam/vertex.cpp
  src/seam/tracker.cpp
  src/robot/correction.cpp
  src/filter/stream_filter.cpp
  src/pipeline/seam_stage.cpp
  src/pipeline/pipeline.cpp
  src/pipeline/frame_queue.cpp)
target_include_directories(seamstream_core PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:include>)
# Eigen is header-only and used only inside the .cpp files: consumers of the installed library need nothing.
target_link_libraries(seamstream_core PRIVATE $<BUILD_INTERFACE:Eigen3::Eigen>)
# -ffp-contract=off: no fused multiply-adds (GCC contracts by default in C++, and every ARM target has
# them), so the Cortex-M7, aarch64 and x86-64 compute the same bits: the firmware's seam is the host's.
target_compile_options(seamstream_core PRIVATE ${SEAMSTREAM_STRICT_WARNINGS} -fno-exceptions -fno-rtti -fno-math-errno -ffp-contract=off)
# Eigen: fixed-size types only, never touch the heap.
target_compile_definitions(seamstream_core PRIVATE EIGEN_NO_MALLOC EIGEN_NO_DEBUG)
# Read in lib/src only (Simplifier::flat_stream_built() tells the rest): no header changes with it.
target_compile_definitions(seamstream_core PRIVATE SEAMSTREAM_FLAT_STREAM=$<BOOL:${SEAMSTREAM_FLAT_STREAM}>)
add_library(seamstream::core ALIAS seamstream_core)
set_target_properties(seamstream_core PROPERTIES EXPORT_NAME core)
install(TARGETS seamstream_core EXPORT seamstreamTargets ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(DIRECTORY include/seamstream DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}
        PATTERN "metrics.hpp" EXCLUDE PATTERN "harness.hpp" EXCLUDE PATTERN "filters.hpp" EXCLUDE PATTERN "registration.hpp" EXCLUDE PATTERN "inspect.hpp" EXCLUDE
        PATTERN "seam_eval.hpp" EXCLUDE PATTERN "sim_wire.hpp" EXCLUDE)  # seamstream_host, not installed

if(NOT SEAMSTREAM_BARE_METAL)
  # host/: the simulator (streaming and allocation-free itself, installed as seamstream::sim) and the
  # metrics and harness, which allocate freely.
  add_library(seamstream_sim STATIC src/host/sim.cpp)
  target_link_libraries(seamstream_sim PUBLIC seamstream_core)
  target_compile_options(seamstream_sim PRIVATE ${SEAMSTREAM_STRICT_WARNINGS} -fno-exceptions -fno-rtti -fno-math-errno)
  add_library(seamstream::sim ALIAS seamstream_sim)
  set_target_properties(seamstream_sim PROPERTIES EXPORT_NAME sim)
  install(TARGETS seamstream_sim EXPORT seamstreamTargets ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR})

  add_library(seamstream_host STATIC src/host/metrics.cpp src/host/harness.cpp src/host/sim_wire.cpp src/host/seam_eval.cpp)
  target_link_libraries(seamstream_host PUBLIC seamstream_core seamstream_sim)
  target_compile_options(seamstream_host PRIVATE ${SEAMSTREAM_STRICT_WARNINGS})
  if(SEAMSTREAM_HOST)
    # Paper 003's whole-cloud pipeline (host/filters, registration, inspect): the CLI's and the
    # tests', not the cross-built tests' (a cross sysroot has no nanoflann). Eigen in full here:
    # host code, never the scanner's.
    find_package(nanoflann REQUIRED)  # libnanoflann-dev (scripts/setup.sh): their k-d tree
    add_library(seamstream_inspect STATIC src/host/kdtree.cpp src/host/filters.cpp src/host/registration.cpp src/host/inspect.cpp)
    # See the file; under the sanitizers nanoflann's searches uninstrumented (the file says why).
    set(kdtree_options -Wno-null-dereference)
    if(SEAMSTREAM_SANITIZE)
      list(APPEND kdtree_options -fno-sanitize=all)
    endif()
    set_source_files_properties(src/host/kdtree.cpp PROPERTIES COMPILE_OPTIONS "${kdtree_options}")
    target_link_libraries(seamstream_inspect PUBLIC seamstream_core Eigen3::Eigen PRIVATE nanoflann::nanoflann)
    target_compile_options(seamstream_inspect PRIVATE ${SEAMSTREAM_STRICT_WARNINGS})
  endif()
endif()
