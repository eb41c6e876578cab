// Logging under everything (the drivers, the daemon, the tools), in the manner of libcamera's
// base/log.h: each file declares a category (PTZCAL_LOG_CATEGORY(kLog, "Visca")) and logs with
// PTZCAL_LOG(kLog, kDebug) << ...; a disabled level costs one branch. Levels are set per category
// at runtime ("Visca:debug,*:info": PTZCAL_LOG_LEVELS, ptzcald's log_levels, the protocol's
// `log-level` command). Lines go to one sink: by default stderr with syslog priority prefixes
// ("<7>") so that journald keeps the severities (sd-daemon(3)); another sink (journald's native
// protocol, a test's capture) replaces it with SetLogSink. Thread-safe.
//
// The syscall wrappers stay silent and return errno; the first caller with context logs, once.
// At debug level the serial and CAN ports dump every frame on the wire in transcript syntax
// ("> 81 01 06 01 FF", "< 90 41 FF"), so a log from the field can become a test.
#pragma once

#include <atomic>
#include <cstdint>
#include <source_location>
#include <span>
#include <sstream>
#include <string>
#include <string_view>

namespace ptzcal {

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

// One finished message with what a structured sink (the journal) keeps beside the text: where
// it was logged, and the job and the device the logging thread works for (ScopedLogContext).
struct LogRecord {
  const LogCategory& category;
  LogLevel level;
  std::string_view text;           // no trailing newline
  std::source_location where;      // line() == 0 when unknown
  int64_t job = 0;                 // the recalibration job, 0 for none
  std::string_view device;         // e.g. "visca[/dev/ttyUSB0#1]", empty for none
};

// Where finished lines go. Write is called once per line, from any thread, never concurrently
// (the logger serialises calls); `text` has no trailing newline. A sink that keeps structure
// overrides WriteRecord, which receives every message; the default passes the text to Write.
class LogSink {
 public:
  virtual ~LogSink() = default;
  virtual void Write(const LogCategory& category, LogLevel level, std::string_view text) = 0;
  virtual void WriteRecord(const LogRecord& record) { Write(record.category, record.level, record.text); }
};

// The job and device the calling thread works for, added to every message it logs while the
// object lives (the job thread names its job, the device thread its head). Scopes nest: an inner
// one with job 0 or an empty device keeps the outer one's value.
class ScopedLogContext {
 public:
  ScopedLogContext(int64_t job, std::string device);
  ~ScopedLogContext();
  ScopedLogContext(const ScopedLogContext&) = delete;
  ScopedLogContext& operator=(const ScopedLogContext&) = delete;

 private:
  int64_t saved_job_;
  std::string saved_device_;
};

// Replaces the sink (nullptr: back to stderr). The sink must outlive its use.
void SetLogSink(LogSink* sink);

// Applies "Server:debug,*:info" (the PTZCAL_LOG_LEVELS syntax) to every category; returns false
// and leaves the levels unchanged when the spec does not parse.
bool ApplyLogLevels(std::string_view spec, std::string* error);
// Sets one category ("*" for all).
bool SetLogLevel(std::string_view category, LogLevel level);

// The stderr sink: timestamps are left to journald; with `prefix_priority` off (an interactive
// terminal) the "<N>" prefix is replaced by a severity word.
void SetLogPriorityPrefix(bool prefix_priority);

void WriteLogLine(const LogCategory& category, LogLevel level, const std::string& text,
                  const std::source_location& where = std::source_location());

// "81 01 06 01 FF": bytes as the transcripts write them.
std::string HexBytes(std::span<const uint8_t> bytes);

class LogMessage {
 public:
  // `where` defaults to the place that constructs the message: the line of the PTZCAL_LOG.
  LogMessage(const LogCategory& category, LogLevel level,
             std::source_location where = std::source_location::current())
      : category_(category), level_(level), where_(where) {}
  ~LogMessage() { WriteLogLine(category_, level_, stream_.str(), where_); }
  std::ostream& stream() { return stream_; }

 private:
  const LogCategory& category_;
  LogLevel level_;
  std::source_location where_;
  std::ostringstream stream_;
};

}  // namespace ptzcal

#define PTZCAL_LOG_CATEGORY(var, name) static ::ptzcal::LogCategory var(name)
// A for-statement rather than if/else, so that `if (x) PTZCAL_LOG(...) << y; else ...` binds as
// written (no dangling else).
#define PTZCAL_LOG(cat, lvl)                                                                     \
  for (bool ptzcal_log_once_ = (cat).Enabled(::ptzcal::LogLevel::lvl); ptzcal_log_once_;        \
       ptzcal_log_once_ = false)                                                                 \
  ::ptzcal::LogMessage((cat), ::ptzcal::LogLevel::lvl).stream()
