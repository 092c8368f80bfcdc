# Benchmarks (Google Benchmark): named scenes, particle-steps per second.
find_package(benchmark REQUIRED)
file(GLOB BENCH_SOURCES CONFIGURE_DEPENDS *.cpp)
if(BENCH_SOURCES)
  add_executable(sigran_bench ${BENCH_SOURCES})
  target_link_libraries(sigran_bench PRIVATE sigran sigran_warnings benchmark::benchmark)
  # Prepared packings are cached next to the binary (preparing one costs minutes).
  target_compile_definitions(sigran_bench PRIVATE SIGRAN_BENCH_DIR="${CMAKE_CURRENT_BINARY_DIR}")
endif()
