add_subdirectory(cli)
if(SEAMSTREAM_TESTS)
  enable_testing()  # so that robot_sim's self-test reaches ctest (this directory is added before the top level enables testing)
endif()
add_subdirectory(robot_sim)
add_executable(seamstream_c_example c_api/main.c)
set_target_properties(seamstream_c_example PROPERTIES C_STANDARD 99 C_STANDARD_REQUIRED ON LINKER_LANGUAGE CXX)
target_compile_options(seamstream_c_example PRIVATE -Wall -Wextra -pedantic)
target_link_libraries(seamstream_c_example PRIVATE seamstream_c m)
# The embedded scan the firmware image runs (firmware_iface/cortex_m7/scan_c.h).
target_include_directories(seamstream_c_example PRIVATE ${PROJECT_SOURCE_DIR}/firmware_iface/cortex_m7)

