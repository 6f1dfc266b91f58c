cmake_minimum_required(VERSION 3.20)
project(seamstream VERSION 0.2.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_C_STANDARD 99)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
include(GNUInstallDirs)

option(SEAMSTREAM_HOST "Build host parts: drivers, CLI, tests, benchmarks" ON)
option(SEAMSTREAM_TESTS "Build the tests" ON)
option(SEAMSTREAM_BENCH "Build the benchmarks" ON)
option(SEAMSTREAM_WERROR "Treat warnings as errors in lib/ and firmware_iface/" ON)
# Config::flat_stream's thinning (docs/algorithm.md, "Flat cells on the fly"). OFF compiles it out of
# lib/ (its share of the flash: docs/c_abi.md): asking for it is then refused (Status::kBadArgument,
# SS_ERR_ARGUMENT), never ignored. Default ON, on every target.
option(SEAMSTREAM_FLAT_STREAM "Build Config::flat_stream (cells predicted flat thinned on the fly)" ON)
set(SEAMSTREAM_SANITIZE "" CACHE STRING "Sanitizers for every target, e.g. address,undefined")

if(SEAMSTREAM_SANITIZE)
  add_compile_options(-fsanitize=${SEAMSTREAM_SANITIZE} -fno-omit-frame-pointer -fno-sanitize-recover=all)
  add_link_options(-fsanitize=${SEAMSTREAM_SANITIZE})
endif()
# The independent test peers (tests/tools' generators, examples/robot_sim's controllers: std, protobuf and
# pugixml only, none of seamstream's code) run uninstrumented in a sanitizer build: the sanitizers are for
# seamstream's code and the tests that drive it; the peers' own checks run in the release build. Under
# ASan the T-profile generator's two self-checks took 16.5 s against 3.9 (2026-12-25).
function(seamstream_unsanitized target)
  if(SEAMSTREAM_SANITIZE)
    target_compile_options(${target} PRIVATE -fno-sanitize=all)
    target_link_options(${target} PRIVATE -fno-sanitize=all)
  endif()
endfunction()

# Strict warnings for the code we ship into firmware.
set(SEAMSTREAM_STRICT_WARNINGS -Wall -Wextra -Wconversion -Wsign-conversion -Wshadow -Wdouble-promotion
    -Wcast-align -Wnull-dereference)
if(SEAMSTREAM_WERROR)
  list(APPEND SEAMSTREAM_STRICT_WARNINGS -Werror)
endif()
# -Wno-restrict: GCC 12 false positive in std::string concatenation (GCC bug 105329); clang has no such
# option. clang's -Wconversion includes -Wsign-conversion, GCC's does not in C++: host code gets the same
# set from both (lib/ and firmware_iface/ have -Wsign-conversion on under both, SEAMSTREAM_STRICT_WARNINGS).
set(SEAMSTREAM_HOST_WARNINGS -Wall -Wextra -Wconversion $<$<CXX_COMPILER_ID:GNU>:-Wno-restrict>
    $<$<CXX_COMPILER_ID:Clang>:-Wno-sign-conversion>)

option(SEAMSTREAM_CROSS_TESTS "Build the core's unit tests for a cross target (run under qemu-user)" OFF)
if(SEAMSTREAM_BARE_METAL)
  # Eigen headers come from the host (header-only); no threads on bare metal.
  find_path(EIGEN3_INCLUDE_DIR Eigen/Dense PATHS /usr/include/eigen3 NO_CMAKE_FIND_ROOT_PATH REQUIRED)
  add_library(Eigen3::Eigen INTERFACE IMPORTED)
  set_target_properties(Eigen3::Eigen PROPERTIES INTERFACE_INCLUDE_DIRECTORIES ${EIGEN3_INCLUDE_DIR})
elseif(CMAKE_CROSSCOMPILING)
  find_path(EIGEN3_INCLUDE_DIR Eigen/Dense PATHS /usr/include/eigen3 NO_CMAKE_FIND_ROOT_PATH REQUIRED)
  add_library(Eigen3::Eigen INTERFACE IMPORTED)
  set_target_properties(Eigen3::Eigen PROPERTIES INTERFACE_INCLUDE_DIRECTORIES ${EIGEN3_INCLUDE_DIR})
  find_package(Threads REQUIRED)
else()
  find_package(Eigen3 3.3 REQUIRED NO_MODULE)
  find_package(Threads REQUIRED)
endif()

add_subdirectory(lib)
add_subdirectory(firmware_iface)
if(SEAMSTREAM_CROSS_TESTS)
  enable_testing()
  add_subdirectory(tests/cross)
endif()
if(SEAMSTREAM_HOST)
  add_subdirectory(drivers)
  add_subdirectory(examples)
  if(SEAMSTREAM_TESTS)
    enable_testing()
    add_subdirectory(tests)
  endif()
endif()

# Installed package: headers, static libraries, a CMake package (find_package(seamstream CONFIG),
# targets seamstream::core, seamstream::sim, seamstream::c, seamstream::rx) and a pkg-config file.
include(CMakePackageConfigHelpers)
install(EXPORT seamstreamTargets NAMESPACE seamstream:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/seamstream)
configure_package_config_file(cmake/seamstreamConfig.cmake.in ${CMAKE_BINARY_DIR}/seamstreamConfig.cmake
                              INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/seamstream)
write_basic_package_version_file(${CMAKE_BINARY_DIR}/seamstreamConfigVersion.cmake COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_BINARY_DIR}/seamstreamConfig.cmake ${CMAKE_BINARY_DIR}/seamstreamConfigVersion.cmake
        DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/seamstream)
configure_file(cmake/seamstream.pc.in ${CMAKE_BINARY_DIR}/seamstream.pc @ONLY)
install(FILES ${CMAKE_BINARY_DIR}/seamstream.pc DESTINATION ${CMAKE_INSTALL_LIBDIR}/pkgconfig)
