#include "daemon/ptzcald/journal_sink.h"

#include <sys/stat.h>
#include <sys/uio.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#define SD_JOURNAL_SUPPRESS_LOCATION  // we pass the caller's CODE_FILE/CODE_LINE ourselves
#include <systemd/sd-journal.h>

namespace ptzcal::daemon {

bool StderrIsJournal() {
  const char* env = std::getenv("JOURNAL_STREAM");
  if (env == nullptr) return false;
  unsigned long long dev = 0, ino = 0;
  if (std::sscanf(env, "%llu:%llu", &dev, &ino) != 2) return false;
  struct stat st;
  if (fstat(STDERR_FILENO, &st) != 0) return false;
  return static_cast<unsigned long long>(st.st_dev) == dev && static_cast<unsigned long long>(st.st_ino) == ino;
}

void JournalSink::Write(const LogCategory& category, LogLevel level, std::string_view text) {
  WriteRecord(LogRecord{category, level, text, std::source_location(), 0, {}});
}

void JournalSink::WriteRecord(const LogRecord& r) {
  // Each field is one iovec "NAME=value"; sd_journal_sendv() sends a value holding a newline in
  // the protocol's binary-safe form, so a multi-line message stays one entry.
  std::vector<std::string> fields;
  fields.reserve(10);
  fields.push_back("MESSAGE=" + std::string(r.text));
  fields.push_back("PRIORITY=" + std::to_string(static_cast<int>(r.level)));
  fields.push_back("SYSLOG_IDENTIFIER=" + identifier_);
  fields.push_back("PTZCAL_CATEGORY=" + r.category.name());
  if (r.where.line() != 0) {
    fields.push_back(std::string("CODE_FILE=") + r.where.file_name());
    fields.push_back("CODE_LINE=" + std::to_string(r.where.line()));
    fields.push_back(std::string("CODE_FUNC=") + r.where.function_name());
  }
  if (r.job != 0) fields.push_back("PTZCAL_JOB=" + std::to_string(r.job));
  if (!r.device.empty()) fields.push_back("PTZCAL_DEVICE=" + std::string(r.device));
  std::vector<iovec> iov;
  iov.reserve(fields.size());
  for (auto& f : fields) iov.push_back(iovec{f.data(), f.size()});
  if (sd_journal_sendv(iov.data(), static_cast<int>(iov.size())) < 0) {
    // The journal is gone (journald restarting): keep the message on stderr, which systemd
    // still reads, rather than lose it.
    // Built with append(): GCC 12 warns falsely (-Wrestrict, PR 105329) on "<" + to_string().
    std::string line;
    line.push_back('<');
    line.push_back(static_cast<char>('0' + static_cast<int>(r.level)));
    line.push_back('>');
    line.append(r.category.name());
    line.append(": ");
    line.append(r.text);
    line.push_back('\n');
    (void)!write(STDERR_FILENO, line.data(), line.size());
  }
}

}  // namespace ptzcal::daemon
