#include "calib/io/json_util.h"

#include <cctype>
#include <cmath>
#include <cstdlib>

namespace ptzcal::calib::io::internal {

std::string ProtectNonFiniteTokens(std::string_view text) {
  static constexpr std::string_view kTokens[] = {"-Infinity", "Infinity", "-NaN", "NaN",
                                                 "-inf",      "inf",      "nan"};
  std::string out;
  out.reserve(text.size());
  bool in_string = false;
  for (size_t i = 0; i < text.size();) {
    const char c = text[i];
    if (in_string) {
      out += c;
      if (c == '\\' && i + 1 < text.size()) {
        out += text[i + 1];
        i += 2;
        continue;
      }
      if (c == '"') in_string = false;
      ++i;
      continue;
    }
    if (c == '"') {
      in_string = true;
      out += c;
      ++i;
      continue;
    }
    bool replaced = false;
    const bool digit_next = i + 1 < text.size() && std::isdigit(static_cast<unsigned char>(text[i + 1]));
    if (std::isdigit(static_cast<unsigned char>(c)) || (c == '-' && digit_next)) {
      // A number too large for a double (1e999) would abort the parse; mark it like NaN so the
      // field is named.
      size_t end = i + 1;
      while (end < text.size() && (std::isdigit(static_cast<unsigned char>(text[end])) ||
                                   text[end] == '.' || text[end] == 'e' || text[end] == 'E' ||
                                   text[end] == '+' || text[end] == '-'))
        ++end;
      const std::string token(text.substr(i, end - i));
      char* parsed_end = nullptr;
      const double v = std::strtod(token.c_str(), &parsed_end);
      if (parsed_end == token.c_str() + token.size() && std::isinf(v)) {
        out += "\"\\u0001ptzcal-nonfinite:";
        out += token;
        out += " (out of the range of a double)\"";
        i = end;
        continue;
      }
      out += token;
      i = end;
      continue;
    }
    const bool at_token_start =
        i == 0 || !(std::isalnum(static_cast<unsigned char>(text[i - 1])) || text[i - 1] == '_');
    if (at_token_start && (c == '-' || c == 'N' || c == 'I' || c == 'i' || c == 'n')) {
      for (std::string_view t : kTokens) {
        if (text.substr(i, t.size()) != t) continue;
        const size_t end = i + t.size();
        if (end < text.size() &&
            (std::isalnum(static_cast<unsigned char>(text[end])) || text[end] == '_'))
          continue;
        out += "\"\\u0001ptzcal-nonfinite:";
        out += t;
        out += '"';
        i = end;
        replaced = true;
        break;
      }
    }
    if (!replaced) {
      out += c;
      ++i;
    }
  }
  return out;
}

Result<nlohmann::json> ParseJsonText(std::string_view text, std::string_view what) {
  const std::string protected_text = ProtectNonFiniteTokens(text);
  try {
    return nlohmann::json::parse(protected_text);
  } catch (const nlohmann::json::out_of_range& e) {
    return MakeError(Errc::kParse, std::string(what) + ": " + e.what());
  } catch (const nlohmann::json::parse_error& e) {
    size_t line = 1, col = 1;
    const size_t end = std::min(e.byte, protected_text.size());
    for (size_t i = 0; i + 1 < end; ++i) {
      if (protected_text[i] == '\n') {
        ++line;
        col = 1;
      } else {
        ++col;
      }
    }
    std::string msg = e.what();
    // nlohmann's text starts "[json.exception.parse_error.101] parse error at line.. :"; keep the
    // part after the last ": " that explains the problem.
    if (auto p = msg.find("syntax error"); p != std::string::npos) msg = msg.substr(p);
    return MakeError(Errc::kParse, std::string(what) + ": JSON syntax error at line " +
                                       std::to_string(line) + ", column " + std::to_string(col) +
                                       ": " + msg);
  }
}

std::string DescribeType(const nlohmann::json& j) {
  if (j.is_string()) {
    const std::string& s = j.get_ref<const std::string&>();
    if (s.rfind(kNonFiniteMarker, 0) == 0) return s.substr(kNonFiniteMarker.size());
    return "string";
  }
  if (j.is_null()) return "null";
  if (j.is_boolean()) return "boolean";
  if (j.is_number()) return "number";
  if (j.is_array()) return "array";
  if (j.is_object()) return "object";
  return "unknown";
}

std::string ErrorList::Join() const {
  std::string out;
  for (size_t i = 0; i < errors_.size(); ++i) {
    if (i) out += "\n";
    out += errors_[i];
  }
  if (count_ > errors_.size())
    out += "\n(" + std::to_string(count_ - errors_.size()) + " more errors not shown)";
  return out;
}

std::optional<double> GetNumber(const nlohmann::json& j, const std::string& prefix,
                                const std::string& field, ErrorList* errors) {
  if (!j.is_number()) {
    errors->Add(prefix, field, "expected a number, got " + DescribeType(j));
    return std::nullopt;
  }
  const double v = j.get<double>();
  if (!std::isfinite(v)) {
    errors->Add(prefix, field, "expected a finite number, got " + j.dump());
    return std::nullopt;
  }
  return v;
}

std::optional<std::string> GetString(const nlohmann::json& j, const std::string& prefix,
                                     const std::string& field, ErrorList* errors) {
  if (!j.is_string() || DescribeType(j) != "string") {
    errors->Add(prefix, field, "expected a string, got " + DescribeType(j));
    return std::nullopt;
  }
  return j.get<std::string>();
}

nlohmann::json JsonNumber(double v) {
  // Integral values within the exact range print as integers ("cx": 250), others keep full
  // precision (nlohmann dumps doubles with 17 significant digits, a round trip).
  if (std::abs(v) < 9.0e15 && v == std::trunc(v)) return static_cast<int64_t>(v);
  return v;
}

}  // namespace ptzcal::calib::io::internal
