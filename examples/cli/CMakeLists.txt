# The seamstream tool: one file per command.
add_executable(seamstream main.cpp cli_common.cpp cmd_simplify.cpp cmd_sim.cpp cmd_demo.cpp cmd_table2.cpp
               cmd_bench_memory.cpp net_common.cpp cmd_record.cpp camera_common.cpp cmd_usb_list.cpp cmd_genicam_list.cpp source_genicam.cpp cmd_sim_udp.cpp cmd_run.cpp run_pipeline.cpp run_link.cpp run_sources.cpp
               run_source_udp.cpp run_source_usb.cpp run_source_pcap.cpp run_source_usbcap.cpp run_source_frames.cpp
               run_source_v4l2.cpp cmd_bench_link.cpp
               cmd_receive.cpp cmd_keygen.cpp cmd_laser_line.cpp cmd_sim_frames.cpp cmd_bench_line.cpp cmd_calibrate_plane.cpp cmd_seam.cpp seam_common.cpp run_robot.cpp cmd_filter.cpp cmd_register.cpp cmd_inspect.cpp)
find_package(PNG REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(CLI11 2 REQUIRED)
target_link_libraries(seamstream PRIVATE seamstream_host seamstream_inspect seamstream_cloudio seamstream_net seamstream_usb seamstream_auth seamstream_drv_robot Threads::Threads
                      PNG::PNG nlohmann_json::nlohmann_json CLI11::CLI11)
target_compile_options(seamstream PRIVATE ${SEAMSTREAM_HOST_WARNINGS})
# CLI11 2.1 (Debian 12's) is header-only and defines its validators in every file that includes it: 4.5 s a
# file at -O2 and 9 s under the sanitizers, for 25 files. Two batches compile it twice instead (one a core;
# 19 files a batch for the 37: at 18 the 37th was a third batch, 13.6 CPU-s at -O3 and 21.7 under the
# sanitizers for one file, 2026-12-25).
# Editing one command then recompiles its batch: -DSEAMSTREAM_CLI_UNITY=OFF for file-by-file builds.
option(SEAMSTREAM_CLI_UNITY "Build the seamstream tool as two unity files (CLI11 parsed twice, not 25 times)" ON)
if(SEAMSTREAM_CLI_UNITY)
  set_target_properties(seamstream PROPERTIES UNITY_BUILD ON UNITY_BUILD_BATCH_SIZE 19)
endif()
