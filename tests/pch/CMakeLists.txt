# One precompiled header for every test binary: GoogleTest, GoogleMock and Eigen take 5-6 s to
# parse in each of about ninety test sources, more than most of the tests' own code. The test
# targets reuse it (ptzcal_add_test, REUSE_FROM), so it is built once per build tree; it holds
# third-party and standard headers only, never a project header, so it cannot hide a missing
# include of the project's own or cross the layering. PTZCAL_PCH=OFF builds without it.
add_library(ptzcal_test_pch STATIC test_pch.cpp)
target_link_libraries(ptzcal_test_pch PRIVATE GTest::gmock GTest::gtest Eigen3::Eigen)
target_compile_definitions(ptzcal_test_pch PRIVATE
  PTZCAL_TEST_DATA_DIR="${PROJECT_SOURCE_DIR}/tests/data"
  PTZCAL_BINARY_DIR="${PROJECT_BINARY_DIR}")
ptzcal_target_options(ptzcal_test_pch)
target_precompile_headers(ptzcal_test_pch PRIVATE
  <gtest/gtest.h> <gmock/gmock.h>
  <Eigen/Core> <Eigen/Geometry> <Eigen/Dense>
  <algorithm> <array> <chrono> <cmath> <cstdint> <cstdio> <cstdlib> <cstring> <expected>
  <filesystem> <fstream> <functional> <limits> <map> <memory> <optional> <random> <set>
  <span> <sstream> <string> <string_view> <thread> <utility> <vector>)
