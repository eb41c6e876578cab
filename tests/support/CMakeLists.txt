# Header-only test support shared by every test folder (matchers; fakes live with their area).
add_library(ptzcal_test_support INTERFACE)
target_include_directories(ptzcal_test_support INTERFACE ${PROJECT_SOURCE_DIR})
target_link_libraries(ptzcal_test_support INTERFACE GTest::gmock Eigen3::Eigen)

# Fakes of one area each (tests/support/<area>/CMakeLists.txt).
ptzcal_add_child_directories()
