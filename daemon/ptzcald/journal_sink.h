// The journald sink of the logger: when journald is ptzcald's log target, each message is sent
// with sd_journal_sendv() as structured fields instead of a stderr line, so that
// `journalctl -u ptzcald PTZCAL_JOB=5` selects one job (docs/telemetry.md lists the fields).
#pragma once

#include <string>

#include "base/log.h"

namespace ptzcal::daemon {

// True when stderr is connected to the journal: $JOURNAL_STREAM holds "DEVICE:INODE" of the
// journal's stream and stderr is that very file (systemd.exec(5) asks for this check, since the
// variable is inherited by children whose stderr may have been redirected).
bool StderrIsJournal();

class JournalSink final : public LogSink {
 public:
  explicit JournalSink(std::string syslog_identifier) : identifier_(std::move(syslog_identifier)) {}
  void Write(const LogCategory& category, LogLevel level, std::string_view text) override;
  void WriteRecord(const LogRecord& record) override;

 private:
  std::string identifier_;
};

}  // namespace ptzcal::daemon
