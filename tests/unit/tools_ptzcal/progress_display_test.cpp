// ProgressDisplay on a real pty (a terminal), on a pipe (not a terminal) and off: a redrawn line
// with the stage, unit and count only once the run is past the delay, kept alive by the ticker
// while nothing reports, erased at the end; one plain line per stage elsewhere; nothing when off.
#include <fcntl.h>
#include <pty.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <chrono>
#include <cstdio>
#include <string>
#include <thread>

#include "tools/ptzcal/progress_display.h"

namespace ptzcal::tools {
namespace {

using namespace std::chrono_literals;

// Everything readable on fd now (non-blocking).
std::string Drain(int fd) {
  const int flags = fcntl(fd, F_GETFL);
  fcntl(fd, F_SETFL, flags | O_NONBLOCK);
  std::string text;
  char buf[4096];
  for (ssize_t n; (n = read(fd, buf, sizeof buf)) > 0;) text.append(buf, static_cast<size_t>(n));
  fcntl(fd, F_SETFL, flags);
  return text;
}

struct Pty {
  int master = -1, slave = -1;
  std::FILE* out = nullptr;
  Pty() {
    if (openpty(&master, &slave, nullptr, nullptr, nullptr) != 0) return;
    out = fdopen(dup(slave), "w");
  }
  ~Pty() {
    if (out) std::fclose(out);
    if (slave >= 0) close(slave);
    if (master >= 0) close(master);
  }
};

TEST(ProgressDisplay, TerminalStaysSilentBeforeTheDelay) {
  Pty pty;
  ASSERT_NE(pty.out, nullptr);
  ASSERT_EQ(isatty(pty.slave), 1);
  ProgressDisplay display(ProgressDisplay::Mode::kAuto, pty.out, pty.slave, 10s);
  display.Update("features", 1, 9);
  std::this_thread::sleep_for(500ms);  // the ticker runs, the run is still "short"
  display.Finish();
  EXPECT_EQ(Drain(pty.master), "");
}

TEST(ProgressDisplay, TerminalShowsARedrawnLinePastTheDelayAndErasesIt) {
  Pty pty;
  ASSERT_NE(pty.out, nullptr);
  ProgressDisplay display(ProgressDisplay::Mode::kAuto, pty.out, pty.slave, 200ms);
  display.Update("match", 3, 8);
  // No further report (a long bundle, say): the ticker draws the line once the delay is past.
  std::this_thread::sleep_for(800ms);
  const std::string shown = Drain(pty.master);
  EXPECT_NE(shown.find("\r\033[Kptzcal: match: pair 3/8 ("), std::string::npos) << shown;
  EXPECT_EQ(shown.find('\n'), std::string::npos) << "a redrawn line, not new lines";
  display.Update("overlaps", 2, 5);
  EXPECT_NE(Drain(pty.master).find("overlaps: pair 2/5"), std::string::npos);
  display.Finish();
  const std::string tail = Drain(pty.master);
  ASSERT_GE(tail.size(), 4u);
  EXPECT_EQ(tail.substr(tail.size() - 4), "\r\033[K");  // the line is erased
  display.Update("solve", 1, 1);                       // after Finish: nothing
  std::this_thread::sleep_for(300ms);
  EXPECT_EQ(Drain(pty.master), "");
}

TEST(ProgressDisplay, PipeGetsOnePlainLinePerStage) {
  int fd[2];
  ASSERT_EQ(pipe(fd), 0);
  std::FILE* out = fdopen(fd[1], "w");
  ASSERT_NE(out, nullptr);
  {
    ProgressDisplay display(ProgressDisplay::Mode::kAuto, out, fd[1], 0ms);
    for (int i = 1; i <= 3; ++i) display.Update("features", i, 3);
    display.Update("match", 1, 2);
    display.Update("match", 2, 2);
    display.Update("solve", 1, 1);
    std::this_thread::sleep_for(300ms);  // no ticker off a terminal
    display.Finish();
  }
  std::fclose(out);
  const std::string text = Drain(fd[0]);
  close(fd[0]);
  EXPECT_EQ(text.find('\r'), std::string::npos);
  EXPECT_EQ(text.find('\033'), std::string::npos);
  int lines = 0;
  for (char c : text) lines += c == '\n';
  EXPECT_EQ(lines, 3) << text;
  EXPECT_NE(text.find("ptzcal: features (3 frames)"), std::string::npos) << text;
  EXPECT_NE(text.find("ptzcal: match (2 pairs)"), std::string::npos) << text;
  EXPECT_NE(text.find("ptzcal: solve"), std::string::npos) << text;
}

TEST(ProgressDisplay, OffWritesNothingEvenOnATerminal) {
  Pty pty;
  ASSERT_NE(pty.out, nullptr);
  {
    ProgressDisplay display(ProgressDisplay::Mode::kOff, pty.out, pty.slave, 0ms);
    display.Update("features", 1, 2);
    std::this_thread::sleep_for(300ms);
    display.Finish();
  }
  EXPECT_EQ(Drain(pty.master), "");
}

TEST(ProgressDisplay, LinesModeOnATerminalPrintsPlainLines) {
  Pty pty;
  ASSERT_NE(pty.out, nullptr);
  {
    ProgressDisplay display(ProgressDisplay::Mode::kLines, pty.out, pty.slave, 0ms);
    display.Update("features", 1, 2);
    display.Update("solve", 1, 1);
    display.Finish();
  }
  const std::string text = Drain(pty.master);
  EXPECT_EQ(text.find('\033'), std::string::npos) << text;
  EXPECT_NE(text.find("ptzcal: features (2 frames)"), std::string::npos) << text;
}

}  // namespace
}  // namespace ptzcal::tools
