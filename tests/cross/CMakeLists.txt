# The core's unit tests for a cross target, run under qemu-user through CMAKE_CROSSCOMPILING_EMULATOR
# (toolchains/aarch64-linux-gnu.cmake). GoogleTest is built from the sources Debian's libgtest-dev ships.
set(INSTALL_GTEST OFF CACHE BOOL "" FORCE)
set(BUILD_GMOCK OFF CACHE BOOL "" FORCE)
add_subdirectory(/usr/src/googletest ${CMAKE_BINARY_DIR}/googletest EXCLUDE_FROM_ALL)
# GoogleTest itself at -O1: its speed does not show under qemu, its -O2 build was 14 CPU-seconds a target.
target_compile_options(gtest PRIVATE -O1)
target_compile_options(gtest_main PRIVATE -O1)
set(dir ${CMAKE_CURRENT_SOURCE_DIR}/..)
add_executable(seamstream_core_tests ${dir}/lib/octree_test.cpp ${dir}/lib/curvature_test.cpp ${dir}/lib/simplifier_test.cpp ${dir}/lib/regression_test.cpp
               ${dir}/lib/table2_test.cpp ${dir}/lib/proto_test.cpp ${dir}/lib/laser_line_test.cpp ${dir}/lib/reduce_test.cpp
               ${dir}/lib/usb_stream_test.cpp ${dir}/lib/seam_test.cpp ${dir}/lib/packed_test.cpp ${dir}/lib/ring_test.cpp)
target_include_directories(seamstream_core_tests PRIVATE ${dir}/lib)
target_compile_definitions(seamstream_core_tests PRIVATE SEAMSTREAM_CROSS=1)  # lighter figure tests under qemu
target_link_libraries(seamstream_core_tests PRIVATE seamstream_host gtest_main)
# Ten GoogleTest shards, not a process a test: under qemu-user a process costs about 0.1 CPU-second to
# start (the emulator translating the loader, libstdc++ and GoogleTest's set-up before the first test),
# 200 of them a target. A shard's output names each test and its result; a failing test fails its shard.
# Skipped tests say why in the shard's output (ctest -V, or --output-on-failure when a shard fails).
set(shards 10)
math(EXPR last "${shards} - 1")
foreach(i RANGE ${last})
  add_test(NAME seamstream_core_tests.shard${i} COMMAND seamstream_core_tests)
  set_tests_properties(seamstream_core_tests.shard${i} PROPERTIES TIMEOUT 1200
                       ENVIRONMENT "GTEST_TOTAL_SHARDS=${shards};GTEST_SHARD_INDEX=${i}")
endforeach()

add_executable(seamstream_abi_test ${dir}/c/abi_test.c)
set_target_properties(seamstream_abi_test PROPERTIES C_STANDARD 99 LINKER_LANGUAGE CXX)
target_link_libraries(seamstream_abi_test PRIVATE seamstream_c seamstream_rx m)
add_test(NAME CAbi.Core COMMAND seamstream_abi_test)
