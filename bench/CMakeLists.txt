# Benchmarks (Google Benchmark): named scenes, particle-steps per second.
find_package(benchmark REQUIRED)
file(GLOB BENCH_SOURCES CONFIGURE_DEPENDS *.cpp)
if(BENCH_SOURCES)
  add_executable(sigran_bench ${BENCH_SOURCES})
  target_link_libraries(sigran_bench PRIVATE sigran sigran_warnings benchmark::benchmark)
endif()
