#include "base/log.h"

#include <cstdio>
#include <cstdlib>
#include <mutex>
#include <vector>

namespace ptzcal {
namespace {

struct Registry {
  std::mutex mutex;
  std::vector<LogCategory*> categories;
  bool prefix_priority = true;
  LogSink* sink = nullptr;  // nullptr: stderr
  std::string pending_spec;  // PTZCAL_LOG_LEVELS, applied to categories as they register
};

Registry& GetRegistry() {
  static Registry* r = new Registry;  // never destroyed: categories are static too
  return *r;
}

bool ParseSpec(std::string_view spec, std::vector<std::pair<std::string, LogLevel>>* out,
               std::string* error) {
  size_t pos = 0;
  while (pos <= spec.size()) {
    size_t comma = spec.find(',', pos);
    if (comma == std::string_view::npos) comma = spec.size();
    std::string_view item = spec.substr(pos, comma - pos);
    pos = comma + 1;
    if (item.empty()) {
      if (comma == spec.size()) break;
      continue;
    }
    size_t colon = item.find(':');
    if (colon == std::string_view::npos) {
      if (error) *error = "expected CATEGORY:LEVEL, got '" + std::string(item) + "'";
      return false;
    }
    LogLevel level;
    if (!ParseLogLevel(item.substr(colon + 1), &level)) {
      if (error) *error = "unknown log level '" + std::string(item.substr(colon + 1)) + "'";
      return false;
    }
    out->emplace_back(std::string(item.substr(0, colon)), level);
    if (comma == spec.size()) break;
  }
  return true;
}

void ApplyParsed(Registry& r, const std::vector<std::pair<std::string, LogLevel>>& items,
                 LogCategory* only) {
  for (const auto& [name, level] : items)
    for (LogCategory* c : r.categories)
      if ((only == nullptr || c == only) && (name == "*" || name == c->name())) c->set_level(level);
}

}  // namespace

std::string_view ToString(LogLevel level) {
  switch (level) {
    case LogLevel::kError: return "error";
    case LogLevel::kWarning: return "warning";
    case LogLevel::kNotice: return "notice";
    case LogLevel::kInfo: return "info";
    case LogLevel::kDebug: return "debug";
  }
  return "info";
}

bool ParseLogLevel(std::string_view name, LogLevel* level) {
  for (LogLevel l : {LogLevel::kError, LogLevel::kWarning, LogLevel::kNotice, LogLevel::kInfo,
                     LogLevel::kDebug}) {
    if (name == ToString(l)) {
      *level = l;
      return true;
    }
  }
  return false;
}

LogCategory::LogCategory(std::string name) : name_(std::move(name)), level_(LogLevel::kInfo) {
  Registry& r = GetRegistry();
  std::lock_guard lock(r.mutex);
  r.categories.push_back(this);
  if (const char* env = std::getenv("PTZCAL_LOG_LEVELS")) {
    std::vector<std::pair<std::string, LogLevel>> items;
    if (ParseSpec(env, &items, nullptr)) ApplyParsed(r, items, this);
  }
}

bool ApplyLogLevels(std::string_view spec, std::string* error) {
  std::vector<std::pair<std::string, LogLevel>> items;
  if (!ParseSpec(spec, &items, error)) return false;
  Registry& r = GetRegistry();
  std::lock_guard lock(r.mutex);
  ApplyParsed(r, items, nullptr);
  return true;
}

bool SetLogLevel(std::string_view category, LogLevel level) {
  Registry& r = GetRegistry();
  std::lock_guard lock(r.mutex);
  bool found = false;
  for (LogCategory* c : r.categories) {
    if (category == "*" || category == c->name()) {
      c->set_level(level);
      found = true;
    }
  }
  return found;
}

void SetLogPriorityPrefix(bool prefix_priority) {
  Registry& r = GetRegistry();
  std::lock_guard lock(r.mutex);
  r.prefix_priority = prefix_priority;
}

void SetLogSink(LogSink* sink) {
  Registry& r = GetRegistry();
  std::lock_guard lock(r.mutex);
  r.sink = sink;
}

std::string HexBytes(std::span<const uint8_t> bytes) {
  static constexpr char kHex[] = "0123456789ABCDEF";
  std::string s;
  s.reserve(bytes.size() * 3);
  for (size_t i = 0; i < bytes.size(); ++i) {
    if (i > 0) s.push_back(' ');
    s.push_back(kHex[bytes[i] >> 4]);
    s.push_back(kHex[bytes[i] & 0xF]);
  }
  return s;
}

namespace {

struct ThreadLogContext {
  int64_t job = 0;
  std::string device;
};

ThreadLogContext& ThisThreadContext() {
  thread_local ThreadLogContext context;
  return context;
}

}  // namespace

ScopedLogContext::ScopedLogContext(int64_t job, std::string device) {
  ThreadLogContext& c = ThisThreadContext();
  saved_job_ = c.job;
  saved_device_ = c.device;
  if (job != 0) c.job = job;
  if (!device.empty()) c.device = std::move(device);
}

ScopedLogContext::~ScopedLogContext() {
  ThreadLogContext& c = ThisThreadContext();
  c.job = saved_job_;
  c.device = std::move(saved_device_);
}

void WriteLogLine(const LogCategory& category, LogLevel level, const std::string& text,
                  const std::source_location& where) {
  Registry& r = GetRegistry();
  std::string line;
  {
    std::lock_guard lock(r.mutex);
    if (r.sink) {
      const ThreadLogContext& c = ThisThreadContext();
      r.sink->WriteRecord(LogRecord{category, level, text, where, c.job, c.device});
      return;
    }
    // Built with append(): GCC 12 warns falsely (-Wrestrict, PR 105329) on "<" + to_string().
    if (r.prefix_priority) {
      line.push_back('<');
      line.push_back(static_cast<char>('0' + static_cast<int>(level)));
      line.push_back('>');
    } else {
      line.append(ToString(level));
      line.append(": ");
    }
  }
  line += category.name();
  line += ": ";
  line += text;
  line += '\n';
  // One write per line so that concurrent threads never interleave within a line.
  std::fwrite(line.data(), 1, line.size(), stderr);
}

}  // namespace ptzcal
