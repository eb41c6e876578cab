#include "daemon/ptzcald/journal_sink.h"

#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cstdlib>
#include <string>

#include "base/log.h"
#include "tests/support/fake_journal.h"

namespace ptzcal::daemon {
namespace {

using ptzcal::testing::RunWithFakeJournal;

PTZCAL_LOG_CATEGORY(kTestLog, "JournalTest");

// The line of the message below, which CODE_LINE must name (the child process logs it).
constexpr int kWarningLine = __LINE__ + 2;
void LogTheWarning() {
  PTZCAL_LOG(kTestLog, kWarning) << "zoom lost its reference at " << 1234;
}

TEST(JournalSink, SendsTheStructuredFields) {
  auto got = RunWithFakeJournal([&] {
    JournalSink sink("ptzcald");
    SetLogSink(&sink);
    {
      ScopedLogContext context(5, "visca[/dev/ttyUSB0#1]");
      LogTheWarning();
    }
    PTZCAL_LOG(kTestLog, kNotice) << "first line\nsecond line";
    SetLogSink(nullptr);
  });
  if (got.error.rfind("unavailable", 0) == 0) GTEST_SKIP() << "no private mount namespace here: " << got.error;
  ASSERT_EQ(got.error, "");
  ASSERT_EQ(got.entries.size(), 2u);
  const auto& e = got.entries[0];
  EXPECT_EQ(e.at("MESSAGE"), "zoom lost its reference at 1234");
  EXPECT_EQ(e.at("PRIORITY"), "4");
  EXPECT_EQ(e.at("SYSLOG_IDENTIFIER"), "ptzcald");
  EXPECT_EQ(e.at("PTZCAL_CATEGORY"), "JournalTest");
  EXPECT_EQ(e.at("PTZCAL_JOB"), "5");
  EXPECT_EQ(e.at("PTZCAL_DEVICE"), "visca[/dev/ttyUSB0#1]");
  EXPECT_NE(e.at("CODE_FILE").find("journal_sink_test.cpp"), std::string::npos) << e.at("CODE_FILE");
  EXPECT_EQ(e.at("CODE_LINE"), std::to_string(kWarningLine));
  EXPECT_NE(e.at("CODE_FUNC").find("LogTheWarning"), std::string::npos) << e.at("CODE_FUNC");
  // Outside the scope: no job, no device; a message with a newline stays one entry.
  const auto& f = got.entries[1];
  EXPECT_EQ(f.at("MESSAGE"), "first line\nsecond line");
  EXPECT_EQ(f.at("PRIORITY"), "5");
  EXPECT_EQ(f.count("PTZCAL_JOB"), 0u);
  EXPECT_EQ(f.count("PTZCAL_DEVICE"), 0u);
}

TEST(JournalSink, ContextsNestAndRestore) {
  auto got = RunWithFakeJournal([&] {
    JournalSink sink("ptzcald");
    SetLogSink(&sink);
    {
      ScopedLogContext job(7, "");
      {
        ScopedLogContext device(7, "pelco-d[/dev/ttyUSB1#2]");
        PTZCAL_LOG(kTestLog, kInfo) << "inner";
      }
      PTZCAL_LOG(kTestLog, kInfo) << "outer";
    }
    SetLogSink(nullptr);
  });
  if (got.error.rfind("unavailable", 0) == 0) GTEST_SKIP() << got.error;
  ASSERT_EQ(got.error, "");
  ASSERT_EQ(got.entries.size(), 2u);
  EXPECT_EQ(got.entries[0].at("PTZCAL_DEVICE"), "pelco-d[/dev/ttyUSB1#2]");
  EXPECT_EQ(got.entries[1].at("PTZCAL_JOB"), "7");
  EXPECT_EQ(got.entries[1].count("PTZCAL_DEVICE"), 0u);
}

TEST(JournalSink, StderrIsJournalOnlyForTheStreamItNames) {
  struct stat st;
  ASSERT_EQ(fstat(STDERR_FILENO, &st), 0);
  const char* saved = std::getenv("JOURNAL_STREAM");
  const std::string saved_value = saved ? saved : "";
  unsetenv("JOURNAL_STREAM");
  EXPECT_FALSE(StderrIsJournal());
  const std::string mine = std::to_string(st.st_dev) + ":" + std::to_string(st.st_ino);
  setenv("JOURNAL_STREAM", mine.c_str(), 1);
  EXPECT_TRUE(StderrIsJournal());
  // Inherited from a parent whose stderr was the journal, while ours was redirected.
  const std::string other = std::to_string(st.st_dev) + ":" + std::to_string(st.st_ino + 1);
  setenv("JOURNAL_STREAM", other.c_str(), 1);
  EXPECT_FALSE(StderrIsJournal());
  setenv("JOURNAL_STREAM", "garbage", 1);
  EXPECT_FALSE(StderrIsJournal());
  if (saved) setenv("JOURNAL_STREAM", saved_value.c_str(), 1);
  else unsetenv("JOURNAL_STREAM");
}

}  // namespace
}  // namespace ptzcal::daemon
