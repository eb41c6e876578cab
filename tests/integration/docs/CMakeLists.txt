# The example alert rules of docs/telemetry.md are valid Prometheus rules (promtool check rules).
add_test(NAME docs/telemetry_alert_rules
         COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/check_alert_rules.sh ${PROJECT_SOURCE_DIR}/docs/telemetry.md)
set_tests_properties(docs/telemetry_alert_rules PROPERTIES SKIP_RETURN_CODE 77 LABELS unit TIMEOUT 60)
