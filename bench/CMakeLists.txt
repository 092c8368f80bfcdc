# Benchmarks: sigran_bench (Google Benchmark, named scenes, particle-steps per second) and sigran_bed
# (the SiGran side of bench/compare_liggghts.py: beds as CSV, timed runs, first-step contact forces).
find_package(benchmark REQUIRED)
add_library(sigran_bed_scene STATIC bed_scene.cpp)
target_link_libraries(sigran_bed_scene PUBLIC sigran PRIVATE sigran_warnings)
target_include_directories(sigran_bed_scene PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})

add_executable(sigran_bench bench_dense_bed.cpp)
target_link_libraries(sigran_bench PRIVATE sigran_bed_scene sigran_warnings benchmark::benchmark)
# Prepared packings are cached next to the binary (preparing one costs minutes).
target_compile_definitions(sigran_bench PRIVATE SIGRAN_BENCH_DIR="${CMAKE_CURRENT_BINARY_DIR}")

add_executable(sigran_bed sigran_bed.cpp)
target_include_directories(sigran_bed PRIVATE ${CLI11_INCLUDE_DIR})
target_link_libraries(sigran_bed PRIVATE sigran_bed_scene sigran_warnings)
