# Standalone build of the libFuzzer target (clang only):
#   cmake -S tests/fuzz -B build-fuzz -DCMAKE_CXX_COMPILER=clang++ && cmake --build build-fuzz
#   build-fuzz/fuzz_ingest -max_total_time=60 CORPUS_DIR
cmake_minimum_required(VERSION 3.20)
project(seamstream_fuzz CXX)
set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(root ${CMAKE_CURRENT_SOURCE_DIR}/../..)
add_executable(fuzz_ingest fuzz_ingest.cpp
  ${root}/lib/src/crc32c.cpp ${root}/lib/src/proto_profile.cpp ${root}/lib/src/proto_reassembler.cpp
  ${root}/lib/src/proto_ingest.cpp ${root}/lib/src/proto_vlp16.cpp)
target_include_directories(fuzz_ingest PRIVATE ${root}/lib/include)
target_compile_options(fuzz_ingest PRIVATE -g -O1 -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=undefined)
target_link_options(fuzz_ingest PRIVATE -fsanitize=fuzzer,address,undefined)
