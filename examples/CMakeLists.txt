add_subdirectory(cli)
add_executable(seamstream_c_example c_api/main.c)
set_target_properties(seamstream_c_example PROPERTIES C_STANDARD 99 C_STANDARD_REQUIRED ON LINKER_LANGUAGE CXX)
target_compile_options(seamstream_c_example PRIVATE -Wall -Wextra -pedantic)
target_link_libraries(seamstream_c_example PRIVATE seamstream_c m)

# The host build of the Cortex-M7 image's work: scripts/check_m7_qemu.sh compares the two.
add_executable(seamstream_m7_reference ${PROJECT_SOURCE_DIR}/tests/c/m7_reference.c ${PROJECT_SOURCE_DIR}/firmware_iface/cortex_m7/scan_run.c)
set_target_properties(seamstream_m7_reference PROPERTIES C_STANDARD 99 C_EXTENSIONS OFF LINKER_LANGUAGE CXX)
target_compile_options(seamstream_m7_reference PRIVATE -Wall -Wextra -ffp-contract=off)
target_link_libraries(seamstream_m7_reference PRIVATE seamstream_c)
