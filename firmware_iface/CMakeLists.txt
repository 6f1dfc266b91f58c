# firmware_iface/: C ABIs over the core, for firmware. No heap, no exceptions crossing the ABI.
add_library(seamstream_rx STATIC src/seamstream_rx.cpp)
target_include_directories(seamstream_rx PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:include>)
target_link_libraries(seamstream_rx PUBLIC seamstream_core)
target_compile_options(seamstream_rx PRIVATE ${SEAMSTREAM_STRICT_WARNINGS} -fno-exceptions -fno-rtti)
add_library(seamstream::rx ALIAS seamstream_rx)

add_library(seamstream_c STATIC src/seamstream_c.cpp src/seamstream_seam.cpp src/seamstream_filter.cpp src/seamstream_split.cpp)
target_include_directories(seamstream_c PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:include>)
target_link_libraries(seamstream_c PUBLIC seamstream_core)
target_compile_options(seamstream_c PRIVATE ${SEAMSTREAM_STRICT_WARNINGS} -fno-exceptions -fno-rtti)
add_library(seamstream::c ALIAS seamstream_c)

# The robot correction's C ABI (seamstream_robot.h): a library of its own beside seamstream_c.
add_library(seamstream_robot_c STATIC src/seamstream_robot.cpp)
target_include_directories(seamstream_robot_c PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:include>)
target_link_libraries(seamstream_robot_c PUBLIC seamstream_core)
target_compile_options(seamstream_robot_c PRIVATE ${SEAMSTREAM_STRICT_WARNINGS} -fno-exceptions -fno-rtti)
add_library(seamstream::robot_c ALIAS seamstream_robot_c)
set_target_properties(seamstream_robot_c PROPERTIES EXPORT_NAME robot_c)
install(TARGETS seamstream_robot_c EXPORT seamstreamTargets ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(FILES include/seamstream/seamstream_robot.h DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/seamstream)

install(TARGETS seamstream_c seamstream_rx EXPORT seamstreamTargets ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(FILES include/seamstream/seamstream.h include/seamstream/seamstream_rx.h include/seamstream/seamstream_seam.h include/seamstream/seamstream_filter.h
              include/seamstream/seamstream_split.h DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/seamstream)

if(SEAMSTREAM_BARE_METAL)
  # The minimal Cortex-M7 firmware image (toolchains/arm-none-eabi-cortex-m7.cmake).
  add_executable(seamstream_m7_firmware cortex_m7/startup.c cortex_m7/main.c cortex_m7/scan_run.c)
  set_target_properties(seamstream_m7_firmware PROPERTIES SUFFIX ".elf" LINKER_LANGUAGE CXX)
  target_link_libraries(seamstream_m7_firmware PRIVATE seamstream_c m)
  target_link_options(seamstream_m7_firmware PRIVATE -T${CMAKE_CURRENT_SOURCE_DIR}/cortex_m7/link.ld -Wl,-Map=seamstream_m7_firmware.map)
  # The same work for QEMU's mps2-an500 (Cortex-M7), results over semihosting (scripts/check_m7_qemu.sh).
  add_executable(seamstream_m7_qemu cortex_m7/startup.c cortex_m7/qemu_main.c cortex_m7/qemu_io.c cortex_m7/scan_run.c)
  set_target_properties(seamstream_m7_qemu PROPERTIES SUFFIX ".elf" LINKER_LANGUAGE CXX)
  target_link_libraries(seamstream_m7_qemu PRIVATE seamstream_c m)
  target_link_options(seamstream_m7_qemu PRIVATE -T${CMAKE_CURRENT_SOURCE_DIR}/cortex_m7/mps2_an500.ld)
  # The same on 1,280-point profiles (scripts/check_m7_qemu.sh against seamstream_m7_reference_1280).
  add_executable(seamstream_m7_qemu_1280 cortex_m7/startup.c cortex_m7/qemu_main.c cortex_m7/qemu_io.c cortex_m7/scan_run.c)
  set_target_properties(seamstream_m7_qemu_1280 PROPERTIES SUFFIX ".elf" LINKER_LANGUAGE CXX)
  target_compile_definitions(seamstream_m7_qemu_1280 PRIVATE SCAN_C_POINTS=1280)
  target_link_libraries(seamstream_m7_qemu_1280 PRIVATE seamstream_c m)
  target_link_options(seamstream_m7_qemu_1280 PRIVATE -T${CMAKE_CURRENT_SOURCE_DIR}/cortex_m7/mps2_an500.ld)
  # The robot correction's cost on QEMU's Cortex-M7 (scripts/check_m7_robot_qemu.sh).
  add_executable(seamstream_m7_robot_qemu cortex_m7/startup.c cortex_m7/robot_qemu.c cortex_m7/qemu_io.c cortex_m7/robot_run.c)
  set_target_properties(seamstream_m7_robot_qemu PROPERTIES SUFFIX ".elf" LINKER_LANGUAGE CXX)
  target_link_libraries(seamstream_m7_robot_qemu PRIVATE seamstream_robot_c m)
  target_link_options(seamstream_m7_robot_qemu PRIVATE -T${CMAKE_CURRENT_SOURCE_DIR}/cortex_m7/mps2_an500.ld)
  foreach(t seamstream_m7_firmware seamstream_m7_qemu seamstream_m7_qemu_1280 seamstream_m7_robot_qemu)
    set_target_properties(${t} PROPERTIES C_EXTENSIONS OFF)  # ISO C: no contraction into fused multiply-adds
    target_compile_options(${t} PRIVATE -ffp-contract=off)
  endforeach()
endif()
set_target_properties(seamstream_c PROPERTIES EXPORT_NAME c)
set_target_properties(seamstream_rx PROPERTIES EXPORT_NAME rx)
