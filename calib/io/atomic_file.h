// Atomic file replacement for every file ptzcal writes (results, exports): the contents go to a
// temporary file in the target's own directory, are fsync'ed, renamed over the target and the
// directory is fsync'ed, so a reader sees the old file or the new one, never a torn one, even
// across a crash. No paper section: this is the project's I/O rule (docs/contributing.md).
#pragma once

#include <string>
#include <string_view>

#include "calib/core/error.h"

namespace ptzcal::calib::io {

// Writes `contents` to `path` atomically. The temporary is "<path>.tmp.XXXXXX" (mkstemp) and is
// removed on any failure. Errors are Errc::kIo with the failing step and strerror(errno).
Result<void> WriteFileAtomic(const std::string& path, std::string_view contents);

// Reads a whole file; Errc::kIo naming the path when it cannot be opened or read.
Result<std::string> ReadFile(const std::string& path);

}  // namespace ptzcal::calib::io
