#include "daemon/core/protocol.h"

#include <cmath>

namespace ptzcal::daemon {
namespace {

constexpr std::pair<ProtoErrc, std::string_view> kNames[] = {
    {ProtoErrc::kBadJson, "bad-json"},
    {ProtoErrc::kLineTooLong, "line-too-long"},
    {ProtoErrc::kUnknownCommand, "unknown-command"},
    {ProtoErrc::kBadArgument, "bad-argument"},
    {ProtoErrc::kBusy, "busy"},
    {ProtoErrc::kOutOfLimits, "out-of-limits"},
    {ProtoErrc::kDevice, "device-error"},
    {ProtoErrc::kNotFound, "not-found"},
    {ProtoErrc::kNoCalibration, "no-calibration"},
    {ProtoErrc::kInternal, "internal"},
};

std::unexpected<ProtoError> BadArg(const char* key, const std::string& what) {
  return std::unexpected(ProtoError{ProtoErrc::kBadArgument, std::string("argument '") + key + "': " + what});
}

std::string TypeName(const nlohmann::json& j) { return j.type_name(); }

std::string Line(const nlohmann::json& j) {
  // Invalid UTF-8 from a client (echoed in an id or message) must not throw here.
  std::string s = j.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
  s += '\n';
  return s;
}

}  // namespace

std::string_view WireName(ProtoErrc code) {
  for (const auto& [c, n] : kNames)
    if (c == code) return n;
  return "internal";
}

std::optional<ProtoErrc> ProtoErrcFromWire(std::string_view name) {
  for (const auto& [c, n] : kNames)
    if (n == name) return c;
  return std::nullopt;
}

std::expected<Request, ProtoError> ParseRequest(std::string_view line, nlohmann::json* id_out) {
  if (id_out) *id_out = nullptr;
  nlohmann::json j = nlohmann::json::parse(line, nullptr, /*allow_exceptions=*/false);
  if (j.is_discarded()) return std::unexpected(ProtoError{ProtoErrc::kBadJson, "not valid JSON"});
  if (!j.is_object())
    return std::unexpected(ProtoError{ProtoErrc::kBadJson, "a request is a JSON object, got " + TypeName(j)});
  Request r;
  if (auto it = j.find("id"); it != j.end()) {
    if (!(it->is_number_integer() || it->is_number_unsigned() || it->is_string()))
      return std::unexpected(ProtoError{ProtoErrc::kBadArgument, "argument 'id': expected an integer or a string"});
    r.id = *it;
    if (id_out) *id_out = *it;
  }
  auto cmd = j.find("command");
  if (cmd == j.end()) return std::unexpected(ProtoError{ProtoErrc::kBadArgument, "argument 'command': missing"});
  if (!cmd->is_string())
    return std::unexpected(ProtoError{ProtoErrc::kBadArgument, "argument 'command': expected a string, got " + TypeName(*cmd)});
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

std::string EncodeError(const nlohmann::json& id, ProtoErrc code, std::string_view message) {
  nlohmann::json j{{"class", "ERROR"}, {"code", WireName(code)}, {"message", message}};
  if (!id.is_null()) j["id"] = id;
  return Line(j);
}

std::string EncodeEvent(std::string_view cls, nlohmann::json body) {
  body["class"] = cls;
  return Line(body);
}

std::expected<std::optional<double>, ProtoError> OptionalNumber(const nlohmann::json& args, const char* key) {
  auto it = args.find(key);
  if (it == args.end() || it->is_null()) return std::optional<double>{};
  if (!it->is_number()) return BadArg(key, "expected a number, got " + TypeName(*it));
  const double v = it->get<double>();
  if (!std::isfinite(v)) return BadArg(key, "must be finite");
  return std::optional<double>(v);
}

std::expected<std::optional<bool>, ProtoError> OptionalBool(const nlohmann::json& args, const char* key) {
  auto it = args.find(key);
  if (it == args.end() || it->is_null()) return std::optional<bool>{};
  if (!it->is_boolean()) return BadArg(key, "expected true or false, got " + TypeName(*it));
  return std::optional<bool>(it->get<bool>());
}

std::expected<std::optional<std::string>, ProtoError> OptionalString(const nlohmann::json& args, const char* key) {
  auto it = args.find(key);
  if (it == args.end() || it->is_null()) return std::optional<std::string>{};
  if (!it->is_string()) return BadArg(key, "expected a string, got " + TypeName(*it));
  return std::optional<std::string>(it->get<std::string>());
}

std::expected<std::optional<int64_t>, ProtoError> OptionalInteger(const nlohmann::json& args, const char* key) {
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
