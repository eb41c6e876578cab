# The bash completion scripts (completions/) complete commands, options and option values.
add_test(NAME completion/bash
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/completion_test.sh ${PROJECT_SOURCE_DIR}/completions)
set_tests_properties(completion/bash PROPERTIES SKIP_RETURN_CODE 77 LABELS unit TIMEOUT 60)
