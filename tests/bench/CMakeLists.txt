find_package(benchmark REQUIRED)
add_executable(seamstream_bench bench_pipeline.cpp bench_laser_line.cpp bench_frames.cpp bench_seam.cpp bench_link.cpp bench_filters.cpp)
target_link_libraries(seamstream_bench PRIVATE seamstream_host seamstream_cloudio benchmark::benchmark)
target_compile_options(seamstream_bench PRIVATE ${SEAMSTREAM_HOST_WARNINGS})

# The two-core C ABI's hand-over alone (a scanline through the PointChannel, no reduction behind it).
add_executable(seamstream_bench_handover bench_handover.cpp)
target_link_libraries(seamstream_bench_handover PRIVATE seamstream_core benchmark::benchmark Threads::Threads)
target_compile_options(seamstream_bench_handover PRIVATE ${SEAMSTREAM_HOST_WARNINGS})

# The peer comparison against PCL (scripts/bench_peers.sh). PCL is a benchmark dependency only:
# built when -DSEAMSTREAM_PEERS=ON and PCL is installed.
option(SEAMSTREAM_PEERS "Build the PCL peer benchmark (needs libpcl-dev)" OFF)
if(SEAMSTREAM_PEERS)
  find_package(PCL 1.13 REQUIRED COMPONENTS common filters features search kdtree)
  find_package(nlohmann_json 3 REQUIRED)
  add_executable(seamstream_peers bench_peers.cpp)
  target_include_directories(seamstream_peers SYSTEM PRIVATE ${PCL_INCLUDE_DIRS})
  target_link_libraries(seamstream_peers PRIVATE seamstream_host seamstream_cloudio ${PCL_LIBRARIES} nlohmann_json::nlohmann_json)
  target_compile_definitions(seamstream_peers PRIVATE ${PCL_DEFINITIONS})
endif()

# Registration's accuracy over the simulator's range and paper 003's iteration tables
# (scripts/bench_register.sh): a plain program, not Google Benchmark (each case is seconds long).
add_executable(seamstream_bench_register bench_register.cpp)
target_link_libraries(seamstream_bench_register PRIVATE seamstream_inspect seamstream_sim seamstream_cloudio)
target_compile_options(seamstream_bench_register PRIVATE ${SEAMSTREAM_HOST_WARNINGS})

# Paper 002's error tables (scripts/bench_feature.sh): every method through the CLI, measured
# against the original cloud.
add_executable(seamstream_bench_feature bench_feature.cpp)
target_link_libraries(seamstream_bench_feature PRIVATE seamstream_host seamstream_cloudio)
target_compile_options(seamstream_bench_feature PRIVATE ${SEAMSTREAM_HOST_WARNINGS})

# Camera frames to reduced cloud with the frames from Aravis's fake GigE Vision camera on the loopback
# interface, in this process (bench_genicam_frames.cpp; docs/genicam.md's throughput section).
pkg_check_modules(ARAVIS_BENCH REQUIRED IMPORTED_TARGET aravis-0.8)
add_executable(seamstream_bench_genicam bench_genicam_frames.cpp)
target_link_libraries(seamstream_bench_genicam PRIVATE seamstream_drv_genicam seamstream_host seamstream_cloudio PkgConfig::ARAVIS_BENCH benchmark::benchmark)
target_compile_options(seamstream_bench_genicam PRIVATE ${SEAMSTREAM_HOST_WARNINGS})

# The seam stage's instructions a profile (callgrind) and its results' CRCs (docs/algorithm.md).
add_executable(seamstream_seam_cost seam_cost.cpp)
target_link_libraries(seamstream_seam_cost PRIVATE seamstream_host)
target_compile_options(seamstream_seam_cost PRIVATE ${SEAMSTREAM_HOST_WARNINGS})
