# Test suite: unit tests (seconds) and validation tests against analytic solutions (minutes).
find_package(GTest REQUIRED)
include(GoogleTest)

function(sigran_test name)
  add_executable(${name} ${ARGN})
  target_link_libraries(${name} PRIVATE sigran sigran_warnings GTest::gtest_main)
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 900)
endfunction()

file(GLOB UNIT_TESTS CONFIGURE_DEPENDS unit/*.cpp)
sigran_test(unit_tests ${UNIT_TESTS})
file(GLOB VALIDATION_TESTS CONFIGURE_DEPENDS validation/*.cpp)
sigran_test(validation_tests ${VALIDATION_TESTS})
