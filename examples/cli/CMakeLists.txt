add_executable(seamstream main.cpp net_commands.cpp)
target_link_libraries(seamstream PRIVATE seamstream_host seamstream_cloudio seamstream_net seamstream_auth Threads::Threads)
target_compile_options(seamstream PRIVATE ${SEAMSTREAM_HOST_WARNINGS})
