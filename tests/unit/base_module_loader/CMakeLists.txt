# The module loader against two tiny modules built here: one that resolves, one with a symbol no
# library defines (which RTLD_NOW must refuse at load time, not at the first call).
add_library(ptzcal_test_module_good MODULE test_module_good.cpp)
add_library(ptzcal_test_module_unresolved MODULE test_module_unresolved.cpp)
set_target_properties(ptzcal_test_module_good ptzcal_test_module_unresolved PROPERTIES
  PREFIX "" LIBRARY_OUTPUT_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR}/modules)
ptzcal_add_test(base_module_loader_test
  SRCS module_loader_test.cpp
  DEPS ptzcal_base_module_loader)
add_dependencies(base_module_loader_test ptzcal_test_module_good ptzcal_test_module_unresolved)
target_compile_definitions(base_module_loader_test PRIVATE
  PTZCAL_TEST_MODULE_DIR="${CMAKE_CURRENT_BINARY_DIR}/modules")
