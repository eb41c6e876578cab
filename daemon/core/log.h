// Logging for ptzcald and ptzctl: categories with runtime levels (PTZCAL_LOG_LEVELS, or the
// `log-level` protocol command), written to stderr with syslog priority prefixes ("<3>") so that
// journald keeps the severities (sd-daemon(3)). Thread-safe; a disabled level costs one branch.
#pragma once

#include <atomic>
#include <sstream>
#include <string>
#include <string_view>

namespace ptzcal::daemon {

enum class LogLevel { kError = 3, kWarning = 4, kNotice = 5, kInfo = 6, kDebug = 7 };

std::string_view ToString(LogLevel level);
bool ParseLogLevel(std::string_view name, LogLevel* level);

class LogCategory {
 public:
  explicit LogCategory(std::string name);
  const std::string& name() const { return name_; }
  LogLevel level() const { return level_.load(std::memory_order_relaxed); }
  void set_level(LogLevel level) { level_.store(level, std::memory_order_relaxed); }
  bool Enabled(LogLevel level) const { return static_cast<int>(level) <= static_cast<int>(this->level()); }

 private:
  std::string name_;
  std::atomic<LogLevel> level_;
};

// Applies "Server:debug,*:info" (the PTZCAL_LOG_LEVELS syntax) to every category; returns false
// and leaves the levels unchanged when the spec does not parse.
bool ApplyLogLevels(std::string_view spec, std::string* error);
// Sets one category ("*" for all).
bool SetLogLevel(std::string_view category, LogLevel level);

// Timestamps are left to journald; with `prefix_priority` off (an interactive terminal) the
// "<N>" prefix is replaced by a severity word.
void SetLogPriorityPrefix(bool prefix_priority);

void WriteLogLine(const LogCategory& category, LogLevel level, const std::string& text);

class LogMessage {
 public:
  LogMessage(const LogCategory& category, LogLevel level) : category_(category), level_(level) {}
  ~LogMessage() { WriteLogLine(category_, level_, stream_.str()); }
  std::ostream& stream() { return stream_; }

 private:
  const LogCategory& category_;
  LogLevel level_;
  std::ostringstream stream_;
};

}  // namespace ptzcal::daemon

#define PTZCAL_LOG_CATEGORY(var, name) static ::ptzcal::daemon::LogCategory var(name)
// A for-statement rather than if/else, so that `if (x) PTZCAL_LOG(...) << y; else ...` binds as
// written (no dangling else).
#define PTZCAL_LOG(cat, lvl)                                                                 \
  for (bool ptzcal_log_once_ = (cat).Enabled(::ptzcal::daemon::LogLevel::lvl); ptzcal_log_once_; \
       ptzcal_log_once_ = false)                                                             \
  ::ptzcal::daemon::LogMessage((cat), ::ptzcal::daemon::LogLevel::lvl).stream()
