// Transcripts: the bytes exchanged with a serial PTZ device, one line each, in the syntax of
// docs/style.md: `> 81 01 06 04 FF` (the controller sends), `< 90 41 FF` (the device
// sends), `@ 350ms` (a pause on the device side), `# Key: value` headers and `#` comments. The
// simulated cameras record them; tests/replay/serial/*.ptzlog are replayed as regression tests
// (docs/transcripts.md has the format, including the `# Call:` / `# Expect:` lines of a replay).
#pragma once

#include <cstdint>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "drivers/common/driver_error.h"

namespace ptzcal::drivers::sim {

struct TranscriptLine {
  enum class Kind { kSend, kReceive, kDelay, kHeader, kComment };
  Kind kind = Kind::kComment;
  std::vector<uint8_t> bytes;  // kSend (controller -> device), kReceive (device -> controller)
  int delay_ms = 0;            // kDelay
  std::string key;             // kHeader: "Call", "Expect", "Serial", ...
  std::string text;            // kHeader value, kComment text
};

struct Transcript {
  std::vector<TranscriptLine> lines;

  std::string Header(std::string_view key) const;  // first header with that key, or ""
  std::string Format() const;
};

Result<Transcript> ParseTranscript(std::string_view text);
Result<std::vector<uint8_t>> ParseHexBytes(std::string_view text);
std::string FormatHex(const std::vector<uint8_t>& bytes);

}  // namespace ptzcal::drivers::sim
