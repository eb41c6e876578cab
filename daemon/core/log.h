// The daemon's names for the base logger (base/log.h), which lives under the drivers so that
// they can log too.
#pragma once

#include "base/log.h"

namespace ptzcal::daemon {

using ::ptzcal::ApplyLogLevels;
using ::ptzcal::LogCategory;
using ::ptzcal::LogLevel;
using ::ptzcal::LogMessage;
using ::ptzcal::LogRecord;
using ::ptzcal::LogSink;
using ::ptzcal::ParseLogLevel;
using ::ptzcal::ScopedLogContext;
using ::ptzcal::SetLogLevel;
using ::ptzcal::SetLogPriorityPrefix;
using ::ptzcal::SetLogSink;
using ::ptzcal::ToString;
using ::ptzcal::WriteLogLine;

}  // namespace ptzcal::daemon
