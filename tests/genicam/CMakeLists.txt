# The GenICam source against Aravis's fake GigE Vision camera on the loopback interface (in-process
# ArvGvFakeCamera, or arv-fake-gv-camera-0.8 as a subprocess), the CLI run as a subprocess. The cases
# share 127.0.0.1:3956 (GVCP), so they never run at once (RESOURCE_LOCK).
pkg_check_modules(ARAVIS_TEST REQUIRED IMPORTED_TARGET aravis-0.8)
find_program(ARV_FAKE_GV_CAMERA arv-fake-gv-camera-0.8 REQUIRED)
add_executable(seamstream_genicam_test genicam_test.cpp)
target_link_libraries(seamstream_genicam_test PRIVATE seamstream_drv_genicam seamstream_cloudio PkgConfig::ARAVIS_TEST
                      GTest::gtest_main)
target_compile_definitions(seamstream_genicam_test PRIVATE SEAMSTREAM_TEST_DATA="${SEAMSTREAM_TEST_DATA}"
                           SEAMSTREAM_CLI="$<TARGET_FILE:seamstream>" ARV_FAKE_GV_CAMERA="${ARV_FAKE_GV_CAMERA}")
target_compile_options(seamstream_genicam_test PRIVATE ${SEAMSTREAM_HOST_WARNINGS})
add_dependencies(seamstream_genicam_test seamstream)
gtest_discover_tests(seamstream_genicam_test DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 300 RESOURCE_LOCK genicam_loopback)
