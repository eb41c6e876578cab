# The journald sink: the fields ptzcald sends, read back from a fake journal socket in a private
# mount namespace (tests/support/fake_journal.h; skipped where one cannot be made).
ptzcal_add_test(daemon_journal_test
  SRCS journal_sink_test.cpp
  DEPS ptzcal_daemon_journal ptzcal_test_support)
