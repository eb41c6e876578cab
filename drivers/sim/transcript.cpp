#include "drivers/sim/transcript.h"

#include <charconv>
#include <cstdio>

namespace ptzcal::drivers::sim {
namespace {

std::string_view Trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t' || s.front() == '\r')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t' || s.back() == '\r')) s.remove_suffix(1);
  return s;
}

}  // namespace

std::string Transcript::Header(std::string_view key) const {
  for (const auto& l : lines)
    if (l.kind == TranscriptLine::Kind::kHeader && l.key == key) return l.text;
  return {};
}

std::string FormatHex(const std::vector<uint8_t>& bytes) {
  std::string s;
  char buf[4];
  for (size_t i = 0; i < bytes.size(); ++i) {
    std::snprintf(buf, sizeof buf, "%02X", bytes[i]);
    if (i) s += ' ';
    s += buf;
  }
  return s;
}

std::string Transcript::Format() const {
  std::string out;
  for (const auto& l : lines) {
    switch (l.kind) {
      case TranscriptLine::Kind::kSend: out += "> " + FormatHex(l.bytes); break;
      case TranscriptLine::Kind::kReceive: out += "< " + FormatHex(l.bytes); break;
      case TranscriptLine::Kind::kDelay: out += "@ " + std::to_string(l.delay_ms) + "ms"; break;
      case TranscriptLine::Kind::kHeader: out += "# " + l.key + ": " + l.text; break;
      case TranscriptLine::Kind::kComment: out += "#" + l.text; break;
    }
    out += '\n';
  }
  return out;
}

Result<std::vector<uint8_t>> ParseHexBytes(std::string_view text) {
  std::vector<uint8_t> out;
  text = Trim(text);
  while (!text.empty()) {
    size_t end = text.find_first_of(" \t");
    std::string_view tok = text.substr(0, end);
    unsigned v = 0;
    auto [p, ec] = std::from_chars(tok.data(), tok.data() + tok.size(), v, 16);
    if (ec != std::errc() || p != tok.data() + tok.size() || tok.size() != 2 || v > 0xFF)
      return MakeError(Errc::kInvalidArgument, "transcript byte '" + std::string(tok) + "' is not two hex digits");
    out.push_back(static_cast<uint8_t>(v));
    if (end == std::string_view::npos) break;
    text = Trim(text.substr(end));
  }
  return out;
}

Result<Transcript> ParseTranscript(std::string_view text) {
  Transcript t;
  int line_no = 0;
  while (!text.empty()) {
    size_t nl = text.find('\n');
    std::string_view raw = text.substr(0, nl);
    text = nl == std::string_view::npos ? std::string_view{} : text.substr(nl + 1);
    ++line_no;
    std::string_view line = Trim(raw);
    if (line.empty()) continue;
    TranscriptLine l;
    auto fail = [&](const std::string& why) {
      return MakeError(Errc::kInvalidArgument, "transcript line " + std::to_string(line_no) + ": " + why);
    };
    char c = line[0];
    std::string_view rest = Trim(line.substr(1));
    if (c == '>' || c == '<') {
      auto bytes = ParseHexBytes(rest);
      if (!bytes) return fail(bytes.error().message);
      if (bytes->empty()) return fail("no bytes");
      l.kind = c == '>' ? TranscriptLine::Kind::kSend : TranscriptLine::Kind::kReceive;
      l.bytes = std::move(*bytes);
    } else if (c == '@') {
      if (rest.size() < 3 || rest.substr(rest.size() - 2) != "ms") return fail("delay must be written like '@ 350ms'");
      std::string_view num = rest.substr(0, rest.size() - 2);
      int ms = 0;
      auto [p, ec] = std::from_chars(num.data(), num.data() + num.size(), ms);
      if (ec != std::errc() || p != num.data() + num.size() || ms < 0 || ms > 60000) return fail("bad delay");
      l.kind = TranscriptLine::Kind::kDelay;
      l.delay_ms = ms;
    } else if (c == '#') {
      size_t colon = rest.find(':');
      bool is_header = colon != std::string_view::npos && colon > 0 &&
                       rest.substr(0, colon).find(' ') == std::string_view::npos;
      if (is_header) {
        l.kind = TranscriptLine::Kind::kHeader;
        l.key = std::string(rest.substr(0, colon));
        l.text = std::string(Trim(rest.substr(colon + 1)));
      } else {
        l.kind = TranscriptLine::Kind::kComment;
        l.text = std::string(line.substr(1));
      }
    } else {
      return fail("must start with '>', '<', '@' or '#'");
    }
    t.lines.push_back(std::move(l));
  }
  return t;
}

}  // namespace ptzcal::drivers::sim
