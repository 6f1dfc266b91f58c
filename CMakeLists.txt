cmake_minimum_required(VERSION 3.20)
project(seamstream VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_C_STANDARD 99)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)

option(SEAMSTREAM_HOST "Build host parts: drivers, CLI, tests, benchmarks" ON)
option(SEAMSTREAM_TESTS "Build the tests" ON)
option(SEAMSTREAM_BENCH "Build the benchmarks" ON)
option(SEAMSTREAM_WERROR "Treat warnings as errors in lib/ and firmware_iface/" ON)
set(SEAMSTREAM_SANITIZE "" CACHE STRING "Sanitizers for every target, e.g. address,undefined")

if(SEAMSTREAM_SANITIZE)
  add_compile_options(-fsanitize=${SEAMSTREAM_SANITIZE} -fno-omit-frame-pointer -fno-sanitize-recover=all)
  add_link_options(-fsanitize=${SEAMSTREAM_SANITIZE})
endif()

# Strict warnings for the code we ship into firmware.
set(SEAMSTREAM_STRICT_WARNINGS -Wall -Wextra -Wconversion -Wsign-conversion -Wshadow -Wdouble-promotion
    -Wcast-align -Wnull-dereference)
if(SEAMSTREAM_WERROR)
  list(APPEND SEAMSTREAM_STRICT_WARNINGS -Werror)
endif()
# -Wno-restrict: GCC 12 false positive in std::string concatenation (GCC bug 105329).
set(SEAMSTREAM_HOST_WARNINGS -Wall -Wextra -Wconversion -Wno-restrict)

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(Threads REQUIRED)

add_subdirectory(lib)
add_subdirectory(firmware_iface)
if(SEAMSTREAM_HOST)
  add_subdirectory(drivers)
  add_subdirectory(examples)
  if(SEAMSTREAM_TESTS)
    enable_testing()
    add_subdirectory(tests)
  endif()
endif()
