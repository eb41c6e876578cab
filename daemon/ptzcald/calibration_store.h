// The state directory: the committed calibration and its history. A commit is atomic (temporary
// file, fsync, rename, fsync of the directory), so however the daemon dies -- SIGKILL mid-write,
// power loss, a full disk -- the file it serves after a restart is the last committed one, whole.
//
//   STATE/calibration.json         the current record (the commit point is its rename)
//   STATE/history/00000042.json    every committed record, by sequence
#pragma once

#include <expected>
#include <optional>
#include <string>
#include <vector>

#include "daemon/core/calibration_record.h"
#include "daemon/core/error.h"

namespace ptzcal::daemon {

class CalibrationStore {
 public:
  // Creates the directories if needed, removes temporaries left by a crash, and loads the current
  // record. A current file that cannot be read (it should never happen, since writes are atomic)
  // falls back to the newest readable history entry, with a warning in load_warning().
  static Result<CalibrationStore> Open(std::string directory, size_t keep_history = 200);

  const std::optional<CalibrationRecord>& current() const { return current_; }
  const std::string& load_warning() const { return load_warning_; }
  const std::string& directory() const { return dir_; }

  // Assigns the next sequence number and the commit time, then writes. On failure nothing changes:
  // the previous record stays current, on disk and in memory.
  Result<CalibrationRecord> Commit(CalibrationRecord record);

  // Newest first, at most `limit`.
  std::vector<CalibrationRecord> History(size_t limit) const;

 private:
  std::string dir_;
  size_t keep_history_ = 200;
  std::optional<CalibrationRecord> current_;
  std::string load_warning_;
};

}  // namespace ptzcal::daemon
