find_package(benchmark REQUIRED)
add_executable(seamstream_bench bench_pipeline.cpp)
target_link_libraries(seamstream_bench PRIVATE seamstream_host benchmark::benchmark)
target_compile_options(seamstream_bench PRIVATE ${SEAMSTREAM_HOST_WARNINGS})
