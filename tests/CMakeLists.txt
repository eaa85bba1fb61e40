# tests/: one GoogleTest executable built from every tests/*_test.cc.
#
# Drop a new foo_test.cc into this directory and it is picked up at the next build (the glob is
# CONFIGURE_DEPENDS); nothing here needs to change. Shared set-up lives in test_util.h.
find_package(GTest REQUIRED)
include(GoogleTest)

file(GLOB TUNEBENCH_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cc)

add_executable(tunebench_tests ${TUNEBENCH_TEST_SOURCES})
target_include_directories(tunebench_tests PRIVATE ${PROJECT_SOURCE_DIR})
# Tests that read the project's own files (corpora, golden values) find them here.
target_compile_definitions(tunebench_tests PRIVATE TUNEBENCH_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
target_link_libraries(tunebench_tests PRIVATE
  tunebench_lib
  tunebench_warnings
  GTest::gtest_main
  GTest::gmock
  Threads::Threads)
if(TARGET tunebench_tuners)
  target_link_libraries(tunebench_tests PRIVATE tunebench_tuners)
endif()
if(TARGET tunebench_experiments)
  target_link_libraries(tunebench_tests PRIVATE tunebench_experiments)
endif()

gtest_discover_tests(tunebench_tests DISCOVERY_TIMEOUT 60)
