# firmware_iface/: C ABIs over the core, for firmware. No heap, no exceptions crossing the ABI.
add_library(seamstream_rx STATIC src/seamstream_rx.cpp)
target_include_directories(seamstream_rx PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:include>)
target_link_libraries(seamstream_rx PUBLIC seamstream_core)
target_compile_options(seamstream_rx PRIVATE ${SEAMSTREAM_STRICT_WARNINGS} -fno-exceptions -fno-rtti)
add_library(seamstream::rx ALIAS seamstream_rx)
