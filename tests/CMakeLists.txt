find_package(GTest REQUIRED)
include(GoogleTest)
if(SEAMSTREAM_SANITIZE)
  # The test programs' own code without line tables under the sanitizers (lib/, drivers/ and the CLI keep
  # scripts/test.sh's -g1): a report still names the test's functions and gives the library's lines, and
  # these files compile about 11% faster (clang 14: 182 CPU-seconds of them, 2026-12-25).
  add_compile_options(-g0)
endif()
set(SEAMSTREAM_TEST_DATA ${CMAKE_CURRENT_SOURCE_DIR}/data)

add_executable(seamstream_tests
  lib/octree_test.cpp
  lib/cell_window_test.cpp
  lib/curvature_test.cpp
  lib/calibration_test.cpp
  lib/feature_test.cpp
  lib/simplifier_test.cpp
  lib/regression_test.cpp
  lib/table2_test.cpp
  lib/metrics_test.cpp
  lib/proto_test.cpp
  lib/frame_test.cpp
  lib/packed_test.cpp
  lib/filters_test.cpp
  lib/registration_test.cpp
  lib/inspect_test.cpp
  lib/stream_filter_test.cpp
  lib/laser_line_test.cpp
  lib/camera_test.cpp
  lib/reduce_test.cpp
  lib/usb_stream_test.cpp
  lib/seam_test.cpp
  lib/ring_test.cpp
  lib/pipeline_test.cpp
  lib/split_test.cpp
  lib/flat_stream_test.cpp
  robot/correction_test.cpp
  robot/codec_test.cpp
  drivers/cloud_io_test.cpp
  drivers/mug_replay_test.cpp
  drivers/capture_replay_test.cpp
  drivers/pcap_reader_test.cpp
  drivers/udp_test.cpp
  drivers/vlp16_test.cpp
  drivers/isotp_test.cpp
  drivers/robot_link_test.cpp
  drivers/auth_test.cpp
  drivers/v4l2_test.cpp
  drivers/pgm_test.cpp
  drivers/usb_real_test.cpp
  drivers/usbmon_test.cpp)
target_include_directories(seamstream_tests PRIVATE lib)
target_link_libraries(seamstream_tests PRIVATE seamstream_host seamstream_inspect seamstream_cloudio seamstream_net seamstream_usb seamstream_auth seamstream_drv_robot protobuf::libprotobuf-lite GTest::gtest_main)
# The robot driver's generated egm.pb.h, for its codec tests.
target_include_directories(seamstream_tests PRIVATE ${CMAKE_BINARY_DIR}/drivers)
target_compile_definitions(seamstream_tests PRIVATE SEAMSTREAM_TEST_DATA="${SEAMSTREAM_TEST_DATA}"
                           SEAMSTREAM_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                           SEAMSTREAM_RX_C_TEST="$<TARGET_FILE:seamstream_rx_c_test>")
target_compile_options(seamstream_tests PRIVATE ${SEAMSTREAM_HOST_WARNINGS})
# GoogleTest, Eigen and the standard headers most tests include, parsed once for the 37 files.
target_precompile_headers(seamstream_tests PRIVATE <gtest/gtest.h> <Eigen/Core> <algorithm> <cmath> <cstdio> <cstring>
                          <filesystem> <fstream> <map> <memory> <string> <vector>)
# GCC 12 then inlines std::string's copies into three tests and warns of a 2^63-byte memcpy inside
# libstdc++ (its known false positive, GCC bug 105329 and its kin); the tests' own warnings stay on.
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU" AND CMAKE_CXX_COMPILER_VERSION VERSION_LESS 13)
  target_compile_options(seamstream_tests PRIVATE -Wno-array-bounds -Wno-stringop-overflow)
endif()
# The stream filter's reference rule must round as lib/ does (built without fused multiply-adds), or a
# build for FMA hardware would move its distances by an ulp from the filter's.
set_source_files_properties(lib/stream_filter_test.cpp PROPERTIES COMPILE_OPTIONS -ffp-contract=off SKIP_PRECOMPILE_HEADERS ON
                            SKIP_UNITY_BUILD_INCLUSION ON)
# The 38 files in batches of 6, each batch one compile (GoogleTest's and Eigen's templates instantiated
# once a batch): 84.6 -> 61.0 CPU-seconds from cold in the release build, 121.7 -> 88.4 (with the robot
# loops' two files) in clang's sanitizer build (2026-12-25). The files share a batch's anonymous
# namespace, so a test file's helpers need names of their own. Editing one test recompiles its batch:
# -DSEAMSTREAM_TESTS_UNITY=OFF builds file by file.
option(SEAMSTREAM_TESTS_UNITY "Build seamstream_tests in unity batches of 6" ON)
if(SEAMSTREAM_TESTS_UNITY)
  set_target_properties(seamstream_tests PROPERTIES UNITY_BUILD ON UNITY_BUILD_BATCH_SIZE 6)
  # GCC takes a batch's included .cpp files for headers and warns that their test fixtures use the
  # file's anonymous namespace (-Wsubobject-linkage), which is right for a .cpp file.
  if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
    target_compile_options(seamstream_tests PRIVATE -Wno-subobject-linkage)
  endif()
endif()
# The sanitizer build runs a representative subset of the simulator's range (tests/lib/table2_test.cpp);
# the release build runs all of it.
if(SEAMSTREAM_SANITIZE)
  target_compile_definitions(seamstream_tests PRIVATE SEAMSTREAM_RANGE_SUBSET=1)
endif()
gtest_discover_tests(seamstream_tests DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600)
add_dependencies(seamstream_tests seamstream_rx_c_test)

# The counting malloc replacement cannot coexist with a sanitizer's own interposition.
if(NOT SEAMSTREAM_SANITIZE)
  add_executable(seamstream_alloc_test lib/alloc_test.cpp)
  target_link_libraries(seamstream_alloc_test PRIVATE seamstream_sim seamstream_c seamstream_rx GTest::gtest_main)
  gtest_discover_tests(seamstream_alloc_test DISCOVERY_TIMEOUT 60)
endif()

add_executable(seamstream_cli_test cli/cli_test.cpp cli/trust_test.cpp cli/units_test.cpp)
target_link_libraries(seamstream_cli_test PRIVATE seamstream_cloudio seamstream_net GTest::gtest_main)
target_compile_definitions(seamstream_cli_test PRIVATE SEAMSTREAM_TEST_DATA="${SEAMSTREAM_TEST_DATA}"
                           SEAMSTREAM_CLI="$<TARGET_FILE:seamstream>" SEAMSTREAM_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                           SEAMSTREAM_GEN_TPROFILE="$<TARGET_FILE:gen_tprofile>")
add_dependencies(seamstream_cli_test seamstream gen_tprofile)
# PCL as the filters' oracle where it is installed (scripts/bench_peers.sh installs it); without
# it the test that needs it says so and skips.
find_package(PCL 1.13 QUIET COMPONENTS common io filters kdtree search features registration)
if(PCL_FOUND AND SEAMSTREAM_SANITIZE)
  # Eigen assumes malloc is not aligned enough under ASan and frees with its own header, PCL's
  # libraries (built without it) allocate with plain malloc: they cannot share a cloud.
  target_compile_definitions(seamstream_cli_test PRIVATE SEAMSTREAM_PCL_SKIP=1)
elseif(PCL_FOUND)
  add_executable(seamstream_pcl_filters peers/pcl_filters.cpp)
  target_include_directories(seamstream_pcl_filters SYSTEM PRIVATE ${PCL_INCLUDE_DIRS})
  target_link_libraries(seamstream_pcl_filters PRIVATE ${PCL_LIBRARIES})
  target_compile_definitions(seamstream_pcl_filters PRIVATE ${PCL_DEFINITIONS})
  add_executable(seamstream_pcl_register peers/pcl_register.cpp)
  target_include_directories(seamstream_pcl_register SYSTEM PRIVATE ${PCL_INCLUDE_DIRS})
  target_link_libraries(seamstream_pcl_register PRIVATE ${PCL_LIBRARIES})
  target_compile_definitions(seamstream_pcl_register PRIVATE ${PCL_DEFINITIONS})
  # Bench-only peers, built by their scripts (--target), not by the test command: each is a PCL-heavy
  # file (about 10 s of CPU) that no test runs.
  # Weld-zone retention against PCL's VoxelGrid at the same count (scripts/bench_feature_range.sh).
  add_executable(seamstream_pcl_weld EXCLUDE_FROM_ALL peers/pcl_weld.cpp)
  target_include_directories(seamstream_pcl_weld SYSTEM PRIVATE ${PCL_INCLUDE_DIRS})
  target_link_libraries(seamstream_pcl_weld PRIVATE ${PCL_LIBRARIES})
  target_compile_definitions(seamstream_pcl_weld PRIVATE ${PCL_DEFINITIONS})
  # The flat plate's holes against VoxelGrid on gen_tprofile scans (scripts/bench_holes.sh).
  add_executable(seamstream_hole_bench EXCLUDE_FROM_ALL peers/hole_bench.cpp)
  target_include_directories(seamstream_hole_bench SYSTEM PRIVATE ${PCL_INCLUDE_DIRS})
  target_link_libraries(seamstream_hole_bench PRIVATE ${PCL_LIBRARIES})
  target_compile_definitions(seamstream_hole_bench PRIVATE ${PCL_DEFINITIONS})
  add_dependencies(seamstream_cli_test seamstream_pcl_filters seamstream_pcl_register)
  target_compile_definitions(seamstream_cli_test PRIVATE SEAMSTREAM_PCL_FILTERS="$<TARGET_FILE:seamstream_pcl_filters>"
                             SEAMSTREAM_PCL_REGISTER="$<TARGET_FILE:seamstream_pcl_register>")
endif()
gtest_discover_tests(seamstream_cli_test DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600)
add_subdirectory(genicam)  # the GenICam source against Aravis's fake camera (tests/genicam)

if(SEAMSTREAM_BENCH)
  add_subdirectory(bench)
endif()

# Regenerates the damaged captures from the clean one (their contents are stated in the tool).
add_executable(make_damaged_captures tools/make_damaged_captures.cpp)
target_link_libraries(make_damaged_captures PRIVATE seamstream_net)
# An independent camera + line-laser frame renderer (written from the physical description alone, std only):
# frames, calib.yml and truth.csv to judge the laser-line extraction by (tools/README_render.md).
add_executable(render_frames tools/render_frames.cpp)
seamstream_unsanitized(render_frames)
add_test(NAME render_frames_self_check COMMAND render_frames --out ${CMAKE_CURRENT_BINARY_DIR}/render_check --frames 3 --self-check)
# An independent T-profile line-scanner cloud generator (written from the geometry alone, std only): PLY
# clouds with true occlusion, the true seam and the noiseless surface (tools/README_gen_tprofile.md).
add_executable(gen_tprofile tools/gen_tprofile.cpp)
seamstream_unsanitized(gen_tprofile)
add_test(NAME gen_tprofile_self_check COMMAND gen_tprofile --out ${CMAKE_CURRENT_BINARY_DIR}/gen_check.ply --length 20 --self-check)
add_test(NAME gen_tprofile_self_check_disturbed COMMAND gen_tprofile --out ${CMAKE_CURRENT_BINARY_DIR}/gen_check_disturbed.ply --length 20
         --sensors 1 --yaw-deg 3 --tilt-deg 5 --bead concave --warp-mm 2 --noise 0.05 --self-check)
add_executable(make_fuzz_corpus fuzz/make_corpus.cpp)
target_link_libraries(make_fuzz_corpus PRIVATE seamstream_net seamstream_cloudio ${LZF_LIBRARY})
target_include_directories(make_fuzz_corpus PRIVATE ${LZF_INCLUDE_DIR})

# The receiver's C ABI, compiled as C99.
add_executable(seamstream_rx_c_test c/rx_c_test.c)
set_target_properties(seamstream_rx_c_test PROPERTIES C_STANDARD 99 C_STANDARD_REQUIRED ON LINKER_LANGUAGE CXX)
target_compile_options(seamstream_rx_c_test PRIVATE -Wall -Wextra -pedantic)
target_link_libraries(seamstream_rx_c_test PRIVATE seamstream_rx)

# The core's C ABI, from C99: its own test program (ctest runs it), and the C example.
# The host build of the Cortex-M7 image's work: scripts/check_m7_qemu.sh compares the two.
add_executable(seamstream_m7_reference c/m7_reference.c ${PROJECT_SOURCE_DIR}/firmware_iface/cortex_m7/scan_run.c)
set_target_properties(seamstream_m7_reference PROPERTIES C_STANDARD 99 C_EXTENSIONS OFF LINKER_LANGUAGE CXX)
target_compile_options(seamstream_m7_reference PRIVATE -Wall -Wextra -ffp-contract=off)
target_link_libraries(seamstream_m7_reference PRIVATE seamstream_c)
# The same work on 1,280-point profiles (a 3-D profiler's line), against seamstream_m7_qemu_1280.
add_executable(seamstream_m7_reference_1280 c/m7_reference.c ${PROJECT_SOURCE_DIR}/firmware_iface/cortex_m7/scan_run.c)
set_target_properties(seamstream_m7_reference_1280 PROPERTIES C_STANDARD 99 C_EXTENSIONS OFF LINKER_LANGUAGE CXX)
target_compile_definitions(seamstream_m7_reference_1280 PRIVATE SCAN_C_POINTS=1280)
target_compile_options(seamstream_m7_reference_1280 PRIVATE -Wall -Wextra -ffp-contract=off)
target_link_libraries(seamstream_m7_reference_1280 PRIVATE seamstream_c)

add_executable(seamstream_abi_test c/abi_test.c)
set_target_properties(seamstream_abi_test PROPERTIES C_STANDARD 99 C_STANDARD_REQUIRED ON LINKER_LANGUAGE CXX)
target_compile_options(seamstream_abi_test PRIVATE -Wall -Wextra -pedantic)
target_link_libraries(seamstream_abi_test PRIVATE seamstream_c seamstream_rx m)
add_test(NAME CAbi.Core COMMAND seamstream_abi_test)
# The C ABI's flat_stream against the C++ Simplifier on the same scans (byte for byte).
add_executable(seamstream_abi_flat_test c/flat_stream_test.cpp)
target_link_libraries(seamstream_abi_flat_test PRIVATE seamstream_c seamstream_sim GTest::gtest_main)
add_test(NAME CAbi.FlatStream COMMAND seamstream_abi_flat_test)
# The two-core C ABI (seamstream_split.h) from C99 with two POSIX threads; its allocation counter
# (tests/alloc_counter.hpp) cannot coexist with a sanitizer's interposition, and is left out there.
find_package(Threads REQUIRED)
if(SEAMSTREAM_SANITIZE)
  add_executable(seamstream_split_c_test c/split_test.c)
  target_compile_definitions(seamstream_split_c_test PRIVATE SPLIT_NO_ALLOC_COUNTER=1)
else()
  add_executable(seamstream_split_c_test c/split_test.c c/split_alloc.cpp)
endif()
set_target_properties(seamstream_split_c_test PROPERTIES C_STANDARD 99 C_STANDARD_REQUIRED ON LINKER_LANGUAGE CXX)
target_compile_options(seamstream_split_c_test PRIVATE $<$<COMPILE_LANGUAGE:C>:-Wall -Wextra -pedantic>)
target_link_libraries(seamstream_split_c_test PRIVATE seamstream_c Threads::Threads m)
add_test(NAME CAbi.Split COMMAND seamstream_split_c_test)
set_tests_properties(CAbi.Split PROPERTIES TIMEOUT 120)
add_test(NAME CAbi.Example COMMAND seamstream_c_example)
# The installed libraries of a sanitizer build need the sanitizer runtime to link: checked in the plain build.
if(NOT SEAMSTREAM_SANITIZE)
  add_test(NAME Package.InstallAndConsume COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/package/check_install.sh ${CMAKE_BINARY_DIR} ${PROJECT_SOURCE_DIR})
endif()

# Every program scripts/test.sh and scripts/demo.sh run (and the toolchains and tests start) comes
# from a package scripts/setup.sh installs, or from Debian's essential set.
find_package(Python3 COMPONENTS Interpreter)
add_test(NAME Setup.InstallsEveryProgramTheCommandsRun
         COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/tools/check_setup_covers_tools.py ${PROJECT_SOURCE_DIR})

# The emulated camera behind a device node, for the CLI binary itself (tests/drivers/v4l2_shim.cpp).
add_library(seamstream_v4l2_shim SHARED drivers/v4l2_shim.cpp ${PROJECT_SOURCE_DIR}/drivers/frames/pgm_io.cpp)
target_include_directories(seamstream_v4l2_shim PRIVATE ${PROJECT_SOURCE_DIR}/drivers/frames/include ${PROJECT_SOURCE_DIR}/drivers/v4l2/include ${PROJECT_SOURCE_DIR}/lib/include)
target_link_libraries(seamstream_v4l2_shim PRIVATE dl)
add_dependencies(seamstream_cli_test seamstream_v4l2_shim)
target_compile_definitions(seamstream_cli_test PRIVATE SEAMSTREAM_V4L2_SHIM="$<TARGET_FILE:seamstream_v4l2_shim>")

# USB profilers: the real libusb against an emulated device (umockdev, in process: libumockdev-preload
# linked in as libusb's own tests do). A binary of its own, as the preload redirects /dev and /sys.
option(SEAMSTREAM_USB_TESTS "The USB tests against an emulated device (needs umockdev)" ON)
find_package(PkgConfig REQUIRED)
pkg_check_modules(UMOCKDEV IMPORTED_TARGET umockdev-1.0)
pkg_check_modules(TEST_LIBUSB IMPORTED_TARGET libusb-1.0)
if(UMOCKDEV_FOUND)
  add_executable(seamstream_usb_test usb/usb_test.cpp)
  target_link_libraries(seamstream_usb_test PRIVATE seamstream_usb seamstream_host PkgConfig::UMOCKDEV GTest::gtest_main)
  target_link_options(seamstream_usb_test PRIVATE -Wl,--push-state,--no-as-needed -lumockdev-preload -Wl,--pop-state)
  gtest_discover_tests(seamstream_usb_test DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 120)
  if(SEAMSTREAM_BENCH)
    find_package(benchmark REQUIRED)
    add_executable(seamstream_usb_bench usb/usb_bench.cpp)
    target_link_libraries(seamstream_usb_bench PRIVATE seamstream_usb seamstream_host PkgConfig::UMOCKDEV benchmark::benchmark)
    target_link_options(seamstream_usb_bench PRIVATE -Wl,--push-state,--no-as-needed -lumockdev-preload -Wl,--pop-state)
  endif()
  # The same device inside the CLI binary (LD_PRELOAD after libumockdev-preload), for the CLI tests.
  add_library(seamstream_usb_shim SHARED usb/usb_shim.cpp ${PROJECT_SOURCE_DIR}/lib/src/host/sim_wire.cpp
              ${PROJECT_SOURCE_DIR}/lib/src/host/sim.cpp ${PROJECT_SOURCE_DIR}/lib/src/proto/in/usb_stream.cpp
              ${PROJECT_SOURCE_DIR}/lib/src/proto/in/profile.cpp ${PROJECT_SOURCE_DIR}/lib/src/core/crc32c.cpp ${PROJECT_SOURCE_DIR}/lib/src/core/rng.cpp
              ${PROJECT_SOURCE_DIR}/drivers/usb/usb_source.cpp ${PROJECT_SOURCE_DIR}/drivers/pcap/pcap_io.cpp)
  target_include_directories(seamstream_usb_shim PRIVATE ${PROJECT_SOURCE_DIR}/lib/include ${PROJECT_SOURCE_DIR}/drivers/usb/include
                             ${PROJECT_SOURCE_DIR}/drivers/pcap/include)
  target_link_libraries(seamstream_usb_shim PRIVATE PkgConfig::UMOCKDEV PkgConfig::TEST_LIBUSB pcap)
  add_dependencies(seamstream_cli_test seamstream_usb_shim)
  target_compile_definitions(seamstream_cli_test PRIVATE SEAMSTREAM_USB_SHIM="$<TARGET_FILE:seamstream_usb_shim>")
elseif(SEAMSTREAM_USB_TESTS)
  message(FATAL_ERROR "umockdev-1.0 not found: bash scripts/setup.sh installs it (libumockdev-dev umockdev), "
                      "or configure with -DSEAMSTREAM_USB_TESTS=OFF to build without the USB tests")
endif()
# The laser-line extractor judged against render_frames' truth over a sweep of lighting and geometry
# (tests/tools/laser_truth_sweep.sh; frames rendered at test time into the build directory).
add_executable(laser_truth tools/laser_truth.cpp)
target_link_libraries(laser_truth PRIVATE seamstream_core)
add_test(NAME laser_line_truth_sweep
         COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/tools/laser_truth_sweep.sh $<TARGET_FILE_DIR:render_frames> ${CMAKE_CURRENT_BINARY_DIR}/laser_truth)

# tests/robot: the robot interfaces. The closed loops run `seamstream run --robot` against the robot
# simulators of examples/robot_sim (an independent implementation of the controllers' side).
if(TARGET seamstream_rsi_sim AND TARGET seamstream_egm_sim)
  add_executable(seamstream_robot_loop_test robot/closed_loop_test.cpp robot/faults_test.cpp)
  if(SEAMSTREAM_TESTS_UNITY)
    set_target_properties(seamstream_robot_loop_test PROPERTIES UNITY_BUILD ON UNITY_BUILD_BATCH_SIZE 2)
  endif()
  find_package(nlohmann_json 3 REQUIRED)
  target_link_libraries(seamstream_robot_loop_test PRIVATE nlohmann_json::nlohmann_json GTest::gtest_main)
  target_compile_options(seamstream_robot_loop_test PRIVATE ${SEAMSTREAM_HOST_WARNINGS})
  target_compile_definitions(seamstream_robot_loop_test PRIVATE SEAMSTREAM_CLI="$<TARGET_FILE:seamstream>"
                             SEAMSTREAM_RSI_SIM="$<TARGET_FILE:seamstream_rsi_sim>" SEAMSTREAM_EGM_SIM="$<TARGET_FILE:seamstream_egm_sim>"
                             SEAMSTREAM_LOOP_DIR="${CMAKE_CURRENT_BINARY_DIR}/robot_loop")
  add_dependencies(seamstream_robot_loop_test seamstream seamstream_rsi_sim seamstream_egm_sim)
  # One loop at a time (RESOURCE_LOCK), beside the other tests: a loop is mostly the controller's
  # real-time cycles (2 s of 15 a 9-loop suite is CPU), and its simulator runs at real-time priority.
  # COST: a fresh build has no timing history, so ctest is told to start this one-at-a-time chain
  # (about a minute) first instead of leaving it as the run's tail.
  gtest_discover_tests(seamstream_robot_loop_test DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 120 RESOURCE_LOCK robot_loop COST 100)
endif()

# The robot correction's C ABI from C99, running the Cortex-M7 image's workload on the host.
add_executable(seamstream_robot_c_test robot/robot_c_test.c ${PROJECT_SOURCE_DIR}/firmware_iface/cortex_m7/robot_run.c)
set_target_properties(seamstream_robot_c_test PROPERTIES C_STANDARD 99 C_STANDARD_REQUIRED ON LINKER_LANGUAGE CXX)
target_compile_options(seamstream_robot_c_test PRIVATE -Wall -Wextra -pedantic)
target_include_directories(seamstream_robot_c_test PRIVATE ${PROJECT_SOURCE_DIR}/firmware_iface/cortex_m7)
target_link_libraries(seamstream_robot_c_test PRIVATE seamstream_robot_c m)
add_test(NAME CAbi.Robot COMMAND seamstream_robot_c_test)
if(NOT SEAMSTREAM_SANITIZE)
  add_executable(seamstream_robot_alloc_test robot/robot_alloc_test.cpp)
  target_link_libraries(seamstream_robot_alloc_test PRIVATE seamstream_drv_robot protobuf::libprotobuf-lite GTest::gtest_main)
  target_include_directories(seamstream_robot_alloc_test PRIVATE ${CMAKE_BINARY_DIR}/drivers)
  gtest_discover_tests(seamstream_robot_alloc_test DISCOVERY_TIMEOUT 60)
endif()
# The answer time with the scan processed in the same process at 2,000 profiles a second: 1,000
# RSI cycles (scripts/bench_robot.sh runs 10,000): p99 <= 1 ms, max < 4 ms, no late answer.
if(TARGET seamstream_rsi_sim)
  add_test(NAME robot_answer_time COMMAND env CYCLES=1000 bash ${PROJECT_SOURCE_DIR}/scripts/bench_robot.sh ${CMAKE_BINARY_DIR})
  set_tests_properties(robot_answer_time PROPERTIES TIMEOUT 120 RUN_SERIAL TRUE)
endif()

# The test programs that start processes and simulators, open sockets and emulated devices and read
# what comes back: none of their own code is hot (what they test is built as everywhere else), and
# their GoogleTest bodies were the builds' slowest files (cli_test.cpp 31 s of CPU at -O3, 45 s under
# the sanitizers at -O1). They compile at -O1 in the release build and -O0 in the sanitizer build (the
# last -O wins).
if(SEAMSTREAM_SANITIZE)
  set(seamstream_light_opt -O0)
else()
  set(seamstream_light_opt -O1)
endif()
foreach(t seamstream_cli_test seamstream_genicam_test seamstream_robot_loop_test seamstream_usb_test)
  if(TARGET ${t})
    target_compile_options(${t} PRIVATE ${seamstream_light_opt})
  endif()
endforeach()
# seamstream_tests' own code (GoogleTest bodies, the test scans, brute-force references) is not what
# it measures: lib/ and drivers/ are built as everywhere else. In the release build it compiles at
# -O1: at -O3 the target took 144 CPU-seconds to build against 88, and its tests ran no faster (165
# against 157 CPU-seconds; 2026-12-24, the 2-core VM, without ccache). The sanitizer build keeps -O1
# there too: at -O0 its tests took twice the CPU (476 against 231 seconds).
if(NOT SEAMSTREAM_SANITIZE)
  target_compile_options(seamstream_tests PRIVATE -O1)
endif()
