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

# The physics of the comparison as a test: on a 500-bead bed at real stiffness (tests/data/bed_500.csv,
# prepared by `sigran_bed prepare --count 500`), the normal contact forces of the first evaluation agree
# with LIGGGHTS's to 1e-6 relative, per contact and per particle; skipped (77) where LIGGGHTS is missing.
if(SIGRAN_BUILD_TESTS AND EXISTS "${SIGRAN_PLOT_PYTHON}")
  add_test(NAME bench.forces_agree_with_liggghts
           COMMAND ${SIGRAN_PLOT_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/compare_liggghts.py --check-only --sizes 500
                   --bed 500=${PROJECT_SOURCE_DIR}/tests/data/bed_500.csv --sigran-bed $<TARGET_FILE:sigran_bed>
                   --work ${CMAKE_CURRENT_BINARY_DIR}/liggghts_check)
  set_tests_properties(bench.forces_agree_with_liggghts PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 300 LABELS bench)
endif()
