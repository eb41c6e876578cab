# The installed systemd units pass systemd-analyze verify.
add_test(NAME systemd/verify_units
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/verify_units.sh ${PROJECT_BINARY_DIR})
set_tests_properties(systemd/verify_units PROPERTIES SKIP_RETURN_CODE 77 LABELS unit TIMEOUT 120)
