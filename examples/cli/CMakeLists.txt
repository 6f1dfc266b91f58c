add_executable(seamstream main.cpp)
target_link_libraries(seamstream PRIVATE seamstream_metrics seamstream_cloudio)
target_compile_options(seamstream PRIVATE ${SEAMSTREAM_HOST_WARNINGS})
