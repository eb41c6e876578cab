#include "daemon/core/protocol.h"

#include <cctype>
#include <cmath>
#include <cstdlib>
#include <vector>

namespace ptzcal::daemon {
namespace {

constexpr std::pair<Errc, std::string_view> kNames[] = {
    {Errc::kBadJson, "bad-json"},
    {Errc::kLineTooLong, "line-too-long"},
    {Errc::kUnknownCommand, "unknown-command"},
    {Errc::kBadArgument, "bad-argument"},
    {Errc::kBusy, "busy"},
    {Errc::kOutOfLimits, "out-of-limits"},
    {Errc::kDevice, "device-error"},
    {Errc::kNotFound, "not-found"},
    {Errc::kNoCalibration, "no-calibration"},
    {Errc::kNotConverged, "not-converged"},
    {Errc::kPoorlyDetermined, "poorly-determined"},
    {Errc::kRejected, "rejected"},
    {Errc::kDegenerateMotion, "degenerate-motion"},
    {Errc::kCancelled, "cancelled"},
    {Errc::kInternal, "internal"},
};

std::unexpected<Error> BadArg(const char* key, const std::string& what) {
  return std::unexpected(Error{Errc::kBadArgument, std::string("argument '") + key + "': " + what});
}

std::string TypeName(const nlohmann::json& j) { return j.type_name(); }

std::string Line(const nlohmann::json& j) {
  // Invalid UTF-8 from a client (echoed in an id or message) must not throw here.
  std::string s = j.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
  s += '\n';
  return s;
}

// A number of valid JSON grammar that overflows a double (1e999): nlohmann's parser refuses the
// whole line for it, which would lose the id and the argument's name.
struct Overflow {
  size_t offset = 0, length = 0;
  std::string key;  // the top-level member it is in
};

std::vector<Overflow> FindOverflowingNumbers(std::string_view line) {
  std::vector<Overflow> found;
  int depth = 0;
  std::string last_string, key;
  for (size_t i = 0; i < line.size(); ++i) {
    const char c = line[i];
    if (c == '"') {
      size_t j = i + 1;
      std::string s;
      while (j < line.size() && line[j] != '"') {
        if (line[j] == '\\') ++j;
        if (j < line.size()) s += line[j];
        ++j;
      }
      last_string = std::move(s);
      i = j;
    } else if (c == ':') {
      if (depth == 1) key = last_string;
    } else if (c == '{' || c == '[') {
      ++depth;
    } else if (c == '}' || c == ']') {
      --depth;
    } else if (c == '-' || (c >= '0' && c <= '9')) {
      size_t j = i;
      while (j < line.size() && (std::isdigit(static_cast<unsigned char>(line[j])) || line[j] == '-' ||
                                 line[j] == '+' || line[j] == '.' || line[j] == 'e' || line[j] == 'E'))
        ++j;
      const std::string token(line.substr(i, j - i));
      if (std::isinf(std::strtod(token.c_str(), nullptr))) found.push_back({i, j - i, key});
      i = j - 1;
    }
  }
  return found;
}

}  // namespace

std::string_view WireName(Errc code) {
  for (const auto& [c, n] : kNames)
    if (c == code) return n;
  return "internal";
}

std::optional<Errc> ErrcFromWire(std::string_view name) {
  for (const auto& [c, n] : kNames)
    if (n == name) return c;
  return std::nullopt;
}

std::expected<Request, Error> ParseRequest(std::string_view line, nlohmann::json* id_out) {
  if (id_out) *id_out = nullptr;
  // The parser takes a NUL for the end of the input and would act on the line before it.
  if (line.find('\0') != std::string_view::npos) return std::unexpected(Error{Errc::kBadJson, "a NUL byte in the line"});
  nlohmann::json j = nlohmann::json::parse(line, nullptr, /*allow_exceptions=*/false);
  std::optional<Overflow> overflow;
  if (j.is_discarded()) {
    // Valid grammar with a number beyond double range: parse it with the number zeroed, so that
    // the error can name the argument and echo the id.
    const auto found = FindOverflowingNumbers(line);
    if (found.empty()) return std::unexpected(Error{Errc::kBadJson, "not valid JSON"});
    std::string patched(line);
    for (auto it = found.rbegin(); it != found.rend(); ++it) patched.replace(it->offset, it->length, "0");
    j = nlohmann::json::parse(patched, nullptr, /*allow_exceptions=*/false);
    if (j.is_discarded()) return std::unexpected(Error{Errc::kBadJson, "not valid JSON"});
    overflow = found.front();
  }
  if (!j.is_object())
    return std::unexpected(Error{Errc::kBadJson, "a request is a JSON object, got " + TypeName(j)});
  Request r;
  if (auto it = j.find("id"); it != j.end()) {
    if (!(it->is_number_integer() || it->is_number_unsigned() || it->is_string()) || (overflow && overflow->key == "id"))
      return std::unexpected(Error{Errc::kBadArgument, "argument 'id': expected an integer or a string"});
    r.id = *it;
    if (id_out) *id_out = *it;
  }
  if (overflow) {
    const std::string token(line.substr(overflow->offset, overflow->length));
    return std::unexpected(Error{Errc::kBadArgument, "argument '" + overflow->key + "': " + token +
                                                         " is outside the range of a number (must be finite)"});
  }
  auto cmd = j.find("command");
  if (cmd == j.end()) return std::unexpected(Error{Errc::kBadArgument, "argument 'command': missing"});
  if (!cmd->is_string())
    return std::unexpected(Error{Errc::kBadArgument, "argument 'command': expected a string, got " + TypeName(*cmd)});
  r.command = cmd->get<std::string>();
  r.args = std::move(j);
  return r;
}

std::string EncodeVersion(std::string_view release) {
  return Line({{"class", "VERSION"},
               {"release", release},
               {"proto_major", kProtoMajor},
               {"proto_minor", kProtoMinor}});
}

std::string EncodeReply(const nlohmann::json& id, std::string_view command, nlohmann::json body) {
  if (!body.is_object()) body = nlohmann::json{{"value", std::move(body)}};
  body["class"] = "REPLY";
  body["command"] = command;
  if (!id.is_null()) body["id"] = id;
  return Line(body);
}

std::string EncodeError(const nlohmann::json& id, Errc code, std::string_view message) {
  nlohmann::json j{{"class", "ERROR"}, {"code", WireName(code)}, {"message", message}};
  if (!id.is_null()) j["id"] = id;
  return Line(j);
}

std::string EncodeEvent(std::string_view cls, nlohmann::json body) {
  body["class"] = cls;
  return Line(body);
}

std::expected<std::optional<double>, Error> OptionalNumber(const nlohmann::json& args, const char* key) {
  auto it = args.find(key);
  if (it == args.end() || it->is_null()) return std::optional<double>{};
  if (!it->is_number()) return BadArg(key, "expected a number, got " + TypeName(*it));
  const double v = it->get<double>();
  if (!std::isfinite(v)) return BadArg(key, "must be finite");
  return std::optional<double>(v);
}

std::expected<std::optional<bool>, Error> OptionalBool(const nlohmann::json& args, const char* key) {
  auto it = args.find(key);
  if (it == args.end() || it->is_null()) return std::optional<bool>{};
  if (!it->is_boolean()) return BadArg(key, "expected true or false, got " + TypeName(*it));
  return std::optional<bool>(it->get<bool>());
}

std::expected<std::optional<std::string>, Error> OptionalString(const nlohmann::json& args, const char* key) {
  auto it = args.find(key);
  if (it == args.end() || it->is_null()) return std::optional<std::string>{};
  if (!it->is_string()) return BadArg(key, "expected a string, got " + TypeName(*it));
  return std::optional<std::string>(it->get<std::string>());
}

std::expected<std::optional<int64_t>, Error> OptionalInteger(const nlohmann::json& args, const char* key) {
  auto it = args.find(key);
  if (it == args.end() || it->is_null()) return std::optional<int64_t>{};
  if (!it->is_number_integer() && !it->is_number_unsigned())
    return BadArg(key, "expected an integer, got " + TypeName(*it));
  return std::optional<int64_t>(it->get<int64_t>());
}

void LineSplitter::Append(const char* data, size_t size) {
  if (discarding_) {
    // Drop bytes of an oversize line until its newline.
    for (size_t i = 0; i < size; ++i) {
      if (data[i] == '\n') {
        discarding_ = false;
        Append(data + i + 1, size - i - 1);
        return;
      }
    }
    return;
  }
  buf_.append(data, size);
}

LineSplitter::Status LineSplitter::Next(std::string* line) {
  const size_t nl = buf_.find('\n', scan_);
  if (nl == std::string::npos) {
    scan_ = buf_.size();
    if (buf_.size() > max_) {
      // Too long and still no newline: drop what we have and the rest of the line.
      buf_.clear();
      scan_ = 0;
      discarding_ = true;
      return Status::kOversize;
    }
    return Status::kNone;
  }
  if (nl > max_) {
    buf_.erase(0, nl + 1);
    scan_ = 0;
    return Status::kOversize;
  }
  line->assign(buf_, 0, nl);
  if (!line->empty() && line->back() == '\r') line->pop_back();
  buf_.erase(0, nl + 1);
  scan_ = 0;
  return Status::kLine;
}

}  // namespace ptzcal::daemon
