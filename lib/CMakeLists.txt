# seamstream core: pure C++, no OS calls, no heap after init, no exceptions, no RTTI.
add_library(seamstream_core STATIC
  src/curvature.cpp
  src/rng.cpp
  src/simplifier.cpp
  src/crc32c.cpp
  src/proto_profile.cpp
  src/proto_reassembler.cpp
  src/proto_vlp16.cpp
  src/proto_ingest.cpp
  src/proto_frame.cpp
  src/proto_isotp.cpp
  src/proto_link.cpp)
target_include_directories(seamstream_core PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:include>)
# Eigen is header-only and used only inside the .cpp files: consumers of the installed library need nothing.
target_link_libraries(seamstream_core PRIVATE $<BUILD_INTERFACE:Eigen3::Eigen>)
target_compile_options(seamstream_core PRIVATE ${SEAMSTREAM_STRICT_WARNINGS} -fno-exceptions -fno-rtti -fno-math-errno)
# Eigen: fixed-size types only, never touch the heap.
target_compile_definitions(seamstream_core PRIVATE EIGEN_NO_MALLOC EIGEN_NO_DEBUG)
add_library(seamstream::core ALIAS seamstream_core)

# Simulator: streaming, allocation-free, usable on target as a self-test source.
add_library(seamstream_sim STATIC src/sim.cpp)
target_link_libraries(seamstream_sim PUBLIC seamstream_core)
target_include_directories(seamstream_sim PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:include>)
target_compile_options(seamstream_sim PRIVATE ${SEAMSTREAM_STRICT_WARNINGS} -fno-exceptions -fno-rtti -fno-math-errno)
add_library(seamstream::sim ALIAS seamstream_sim)

if(SEAMSTREAM_HOST OR SEAMSTREAM_CROSS_TESTS)
  # Host-side quality metrics (allocate freely).
  add_library(seamstream_metrics STATIC src/metrics.cpp src/harness.cpp)
  target_link_libraries(seamstream_metrics PUBLIC seamstream_core seamstream_sim)
  target_compile_options(seamstream_metrics PRIVATE ${SEAMSTREAM_STRICT_WARNINGS})
endif()

install(TARGETS seamstream_core seamstream_sim EXPORT seamstreamTargets ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(DIRECTORY include/seamstream DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}
        PATTERN "harness.hpp" EXCLUDE PATTERN "metrics.hpp" EXCLUDE)
set_target_properties(seamstream_core PROPERTIES EXPORT_NAME core)
set_target_properties(seamstream_sim PROPERTIES EXPORT_NAME sim)
