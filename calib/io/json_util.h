// Helpers shared by the JSON readers of calib/io (not installed, not part of the API): a checked
// accessor that records errors with the path of the field, and round-trip number formatting.
#pragma once

#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "calib/core/error.h"

namespace ptzcal::calib::io::internal {

inline constexpr size_t kMaxReportedErrors = 20;
inline constexpr std::string_view kNonFiniteMarker = "\x01ptzcal-nonfinite:";

// Replaces bare NaN / Infinity / -Infinity tokens outside strings (not JSON, but written by
// Python's json module and others) by marker strings, so the reader can name the field they
// stand in instead of failing with a syntax error.
std::string ProtectNonFiniteTokens(std::string_view text);

// Parses with nlohmann::json; a syntax error becomes Errc::kParse with line and column.
Result<nlohmann::json> ParseJsonText(std::string_view text, std::string_view what);

// "string", "number", "NaN", ... for the message "expected X, got Y".
std::string DescribeType(const nlohmann::json& j);

// Collects errors; each is prefixed by the context given at the time (e.g. `problems[0] "p1": `).
class ErrorList {
 public:
  void Add(const std::string& prefix, const std::string& field, const std::string& what) {
    if (errors_.size() < kMaxReportedErrors) errors_.push_back(prefix + field + ": " + what);
    ++count_;
  }
  bool Empty() const { return count_ == 0; }
  std::string Join() const;

 private:
  std::vector<std::string> errors_;
  size_t count_ = 0;
};

// A finite number at j; records an error naming `field` otherwise.
std::optional<double> GetNumber(const nlohmann::json& j, const std::string& prefix,
                                const std::string& field, ErrorList* errors);
std::optional<std::string> GetString(const nlohmann::json& j, const std::string& prefix,
                                     const std::string& field, ErrorList* errors);

// Round-trip formatting of a double for JSON (never NaN: callers check finiteness first).
nlohmann::json JsonNumber(double v);

}  // namespace ptzcal::calib::io::internal
