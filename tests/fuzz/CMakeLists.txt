# Standalone build of the libFuzzer targets (clang only):
#   cmake -S tests/fuzz -B build-fuzz -DCMAKE_CXX_COMPILER=clang++ && cmake --build build-fuzz
#   build-fuzz/fuzz_ingest -max_total_time=60 CORPUS_DIR
#   build-fuzz/fuzz_frame -max_total_time=60 CORPUS_DIR
#   build-fuzz/fuzz_cloud -max_total_time=60 -dict=tests/fuzz/cloud.dict CORPUS_DIR
cmake_minimum_required(VERSION 3.20)
project(seamstream_fuzz CXX)
set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(src ${CMAKE_CURRENT_SOURCE_DIR}/../../lib/src)
function(fuzz_target name)
  add_executable(${name} ${ARGN})
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/../../lib/include)
  target_compile_options(${name} PRIVATE -g -O1 -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=undefined)
  target_link_options(${name} PRIVATE -fsanitize=fuzzer,address,undefined)
endfunction()
# SSPF packets through the parser and the reassembler.
fuzz_target(fuzz_ingest fuzz_ingest.cpp ${src}/core/crc32c.cpp ${src}/proto/in/profile.cpp ${src}/proto/in/reassembler.cpp
            ${src}/proto/in/ingest.cpp ${src}/proto/in/vlp16.cpp)
# SSRF robot-link frames through the receiver (CRC fixed up by the target, so the fuzzer reaches the payload).
fuzz_target(fuzz_frame fuzz_frame.cpp ${src}/core/crc32c.cpp ${src}/proto/out/frame.cpp ${src}/proto/out/packed.cpp)
# Cloud files through every reader (PLY, PCD incl. binary_compressed, XYZ).
find_path(LZF_INCLUDE_DIR lzf.h PATH_SUFFIXES liblzf REQUIRED)
find_library(LZF_LIBRARY lzf REQUIRED)
fuzz_target(fuzz_cloud fuzz_cloud.cpp ${CMAKE_CURRENT_SOURCE_DIR}/../../drivers/cloud/cloud_io.cpp)
target_include_directories(fuzz_cloud PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/../../drivers/cloud/include ${LZF_INCLUDE_DIR})
target_link_libraries(fuzz_cloud PRIVATE ${LZF_LIBRARY})
