# Nothing includes upwards: daemon/ never includes tools/, drivers/ neither daemon/ nor tools/.
add_test(NAME layering/includes COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/check_layering.sh ${PROJECT_SOURCE_DIR})
set_tests_properties(layering/includes PROPERTIES LABELS unit TIMEOUT 60)
