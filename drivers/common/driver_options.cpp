#include "drivers/common/driver_options.h"

#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <sstream>

namespace ptzcal::drivers {
namespace {

std::string FormatNumber(double v) {
  std::ostringstream os;
  os << v;
  return os.str();
}

std::string FormatBound(const OptionSpec& spec, double v) {
  if (spec.type == OptionType::kInteger) return std::to_string(static_cast<int64_t>(v));
  return FormatNumber(v);
}

// "1..255", ">= 1", "<= 5", or "" for an unbounded option.
std::string RangeText(const OptionSpec& spec) {
  const bool has_min = std::isfinite(spec.min), has_max = std::isfinite(spec.max);
  if (has_min && has_max) return FormatBound(spec, spec.min) + ".." + FormatBound(spec, spec.max);
  if (has_min) return ">= " + FormatBound(spec, spec.min);
  if (has_max) return "<= " + FormatBound(spec, spec.max);
  return "";
}

std::string TypeOfValue(const OptionValue& v) {
  switch (v.index()) {
    case 0: return "boolean";
    case 1: return "integer";
    case 2: return "number";
    case 3: return "string";
    default: return "range";
  }
}

std::string ChoiceList(const std::vector<std::string>& choices) {
  std::string s;
  for (size_t i = 0; i < choices.size(); ++i) {
    if (i > 0) s += i + 1 == choices.size() ? " or " : ", ";
    s += choices[i];
  }
  return s;
}

// Parses command-line text as the option's type; nullopt with *why set when it does not parse.
std::optional<OptionValue> FromText(const OptionSpec& spec, const std::string& text, std::string* why) {
  switch (spec.type) {
    case OptionType::kNumberRange: {
      // "min,max", brackets and spaces allowed: "[-170, 170]".
      std::string t;
      for (char c : text)
        if (c != ' ' && c != '[' && c != ']') t.push_back(c);
      const size_t comma = t.find(',');
      const std::string a = comma == std::string::npos ? "" : t.substr(0, comma);
      const std::string b = comma == std::string::npos ? "" : t.substr(comma + 1);
      char* end_a = nullptr;
      char* end_b = nullptr;
      errno = 0;
      const double lo = std::strtod(a.c_str(), &end_a);
      const double hi = std::strtod(b.c_str(), &end_b);
      if (a.empty() || b.empty() || *end_a != '\0' || *end_b != '\0' || errno == ERANGE) {
        *why = "expected two numbers MIN,MAX, got '" + text + "'";
        return std::nullopt;
      }
      return OptionValue(NumberRange{lo, hi});
    }
    case OptionType::kString: return OptionValue(text);
    case OptionType::kBoolean:
      if (text == "true") return OptionValue(true);
      if (text == "false") return OptionValue(false);
      *why = "expected true or false, got '" + text + "'";
      return std::nullopt;
    case OptionType::kInteger: {
      errno = 0;
      char* end = nullptr;
      const long long v = std::strtoll(text.c_str(), &end, 10);
      if (text.empty() || *end != '\0' || errno == ERANGE) {
        *why = "expected an integer, got '" + text + "'";
        return std::nullopt;
      }
      return OptionValue(static_cast<int64_t>(v));
    }
    case OptionType::kNumber: {
      errno = 0;
      char* end = nullptr;
      const double v = std::strtod(text.c_str(), &end);
      if (text.empty() || *end != '\0' || errno == ERANGE) {
        *why = "expected a number, got '" + text + "'";
        return std::nullopt;
      }
      return OptionValue(v);
    }
  }
  return std::nullopt;
}

// A typed value checked against the declared type; an integer is accepted where a number is
// declared (TOML writes 10 and 10.0 differently).
std::optional<OptionValue> FromTyped(const OptionSpec& spec, const OptionValue& v, std::string* why) {
  switch (spec.type) {
    case OptionType::kString:
      if (std::holds_alternative<std::string>(v)) return v;
      *why = "expected a string, got " + TypeOfValue(v);
      return std::nullopt;
    case OptionType::kBoolean:
      if (std::holds_alternative<bool>(v)) return v;
      *why = "expected true or false, got " + TypeOfValue(v);
      return std::nullopt;
    case OptionType::kInteger:
      if (std::holds_alternative<int64_t>(v)) return v;
      *why = "expected an integer, got " + TypeOfValue(v);
      return std::nullopt;
    case OptionType::kNumber:
      if (std::holds_alternative<double>(v)) return v;
      if (auto* i = std::get_if<int64_t>(&v)) return OptionValue(static_cast<double>(*i));
      *why = "expected a number, got " + TypeOfValue(v);
      return std::nullopt;
    case OptionType::kNumberRange:
      if (std::holds_alternative<NumberRange>(v)) return v;
      *why = "expected [min, max], got " + TypeOfValue(v);
      return std::nullopt;
  }
  return std::nullopt;
}

std::optional<std::string> CheckRange(const OptionSpec& spec, const OptionValue& v) {
  double x = 0.0;
  if (auto* i = std::get_if<int64_t>(&v)) x = static_cast<double>(*i);
  else if (auto* d = std::get_if<double>(&v)) x = *d;
  else if (auto* r = std::get_if<NumberRange>(&v)) {
    if (!std::isfinite(r->min) || !std::isfinite(r->max)) return "must be finite";
    if (!(r->min < r->max)) return "min must be below max, got " + FormatValue(v);
    for (double end : {r->min, r->max})
      if (end < spec.min || end > spec.max) return "each end must be in " + RangeText(spec) + ", got " + FormatValue(v);
    return std::nullopt;
  } else if (auto* s = std::get_if<std::string>(&v)) {
    if (spec.choices.empty()) return std::nullopt;
    for (const auto& c : spec.choices)
      if (*s == c) return std::nullopt;
    return "'" + *s + "' is not one of " + ChoiceList(spec.choices);
  } else {
    return std::nullopt;
  }
  if (!std::isfinite(x)) return "must be finite";
  if (x < spec.min || x > spec.max) {
    const std::string range = RangeText(spec);
    return "must be " + (range[0] == '>' || range[0] == '<' ? range : "in " + range) + ", got " + FormatValue(v);
  }
  return std::nullopt;
}

}  // namespace

OptionSpec StringOption(std::string key, std::string doc, std::string default_value, std::vector<std::string> choices) {
  OptionSpec s;
  s.key = std::move(key);
  s.type = OptionType::kString;
  s.doc = std::move(doc);
  s.default_value = OptionValue(std::move(default_value));
  s.choices = std::move(choices);
  return s;
}

OptionSpec RequiredString(std::string key, std::string doc) {
  OptionSpec s;
  s.key = std::move(key);
  s.type = OptionType::kString;
  s.doc = std::move(doc);
  s.required = true;
  return s;
}

OptionSpec OptionalString(std::string key, std::string doc, std::vector<std::string> choices) {
  OptionSpec s;
  s.key = std::move(key);
  s.type = OptionType::kString;
  s.doc = std::move(doc);
  s.choices = std::move(choices);
  return s;
}

namespace {
// An integer or number option with a range; the two public makers differ only in the type.
OptionSpec RangedOption(std::string key, OptionType type, std::string doc, OptionValue default_value,
                        double min, double max) {
  OptionSpec s;
  s.key = std::move(key);
  s.type = type;
  s.doc = std::move(doc);
  s.default_value = std::move(default_value);
  s.min = min;
  s.max = max;
  return s;
}
}  // namespace

OptionSpec IntegerOption(std::string key, std::string doc, int64_t default_value, double min, double max) {
  return RangedOption(std::move(key), OptionType::kInteger, std::move(doc), OptionValue(default_value), min,
                      max);
}

OptionSpec RequiredInteger(std::string key, std::string doc, double min, double max) {
  OptionSpec s = IntegerOption(std::move(key), std::move(doc), 0, min, max);
  s.default_value.reset();
  s.required = true;
  return s;
}

OptionSpec NumberOption(std::string key, std::string doc, double default_value, double min, double max) {
  return RangedOption(std::move(key), OptionType::kNumber, std::move(doc), OptionValue(default_value), min,
                      max);
}

OptionSpec RequiredNumber(std::string key, std::string doc, double min, double max) {
  OptionSpec s = NumberOption(std::move(key), std::move(doc), 0.0, min, max);
  s.default_value.reset();
  s.required = true;
  return s;
}

OptionSpec OptionalNumberRange(std::string key, std::string doc, double min, double max) {
  OptionSpec s;
  s.key = std::move(key);
  s.type = OptionType::kNumberRange;
  s.doc = std::move(doc);
  s.min = min;
  s.max = max;
  return s;
}

OptionSpec BooleanOption(std::string key, std::string doc, bool default_value) {
  OptionSpec s;
  s.key = std::move(key);
  s.type = OptionType::kBoolean;
  s.doc = std::move(doc);
  s.default_value = OptionValue(default_value);
  return s;
}

std::string_view ToString(OptionType type) {
  switch (type) {
    case OptionType::kString: return "string";
    case OptionType::kInteger: return "integer";
    case OptionType::kNumber: return "number";
    case OptionType::kBoolean: return "boolean";
    case OptionType::kNumberRange: return "[min, max]";
  }
  return "string";
}

std::string DescribeValue(const OptionSpec& spec) {
  if (spec.type == OptionType::kString && !spec.choices.empty()) return "one of " + ChoiceList(spec.choices);
  std::string s(ToString(spec.type));
  if (const std::string range = RangeText(spec); !range.empty())
    s += (spec.type == OptionType::kNumberRange ? ", each " : " ") + range;
  return s;
}

std::string FormatValue(const OptionValue& value) {
  switch (value.index()) {
    case 0: return std::get<bool>(value) ? "true" : "false";
    case 1: return std::to_string(std::get<int64_t>(value));
    case 2: return FormatNumber(std::get<double>(value));
    case 3: return "\"" + std::get<std::string>(value) + "\"";
    default: {
      const auto& r = std::get<NumberRange>(value);
      std::string t = "[";
      t.append(FormatNumber(r.min)).append(", ").append(FormatNumber(r.max)).append("]");
      return t;
    }
  }
}

std::string FormatDefault(const OptionSpec& spec) {
  return spec.default_value ? FormatValue(*spec.default_value) : "";
}

std::string OptionValues::String(std::string_view key, std::string fallback) const {
  auto it = values_.find(key);
  if (it == values_.end()) return fallback;
  if (auto* s = std::get_if<std::string>(&it->second)) return *s;
  return fallback;
}

int64_t OptionValues::Integer(std::string_view key, int64_t fallback) const {
  auto it = values_.find(key);
  if (it == values_.end()) return fallback;
  if (auto* i = std::get_if<int64_t>(&it->second)) return *i;
  return fallback;
}

std::optional<NumberRange> OptionValues::Range(std::string_view key) const {
  auto it = values_.find(key);
  if (it == values_.end()) return std::nullopt;
  if (auto* r = std::get_if<NumberRange>(&it->second)) return *r;
  return std::nullopt;
}

double OptionValues::Number(std::string_view key, double fallback) const {
  auto it = values_.find(key);
  if (it == values_.end()) return fallback;
  if (auto* d = std::get_if<double>(&it->second)) return *d;
  if (auto* i = std::get_if<int64_t>(&it->second)) return static_cast<double>(*i);
  return fallback;
}

bool OptionValues::Boolean(std::string_view key, bool fallback) const {
  auto it = values_.find(key);
  if (it == values_.end()) return fallback;
  if (auto* b = std::get_if<bool>(&it->second)) return *b;
  return fallback;
}

void OptionValues::Erase(std::string_view key) {
  auto it = values_.find(key);
  if (it != values_.end()) values_.erase(it);
}

std::variant<OptionValues, OptionIssues> ValidateOptions(const std::vector<OptionSpec>& specs,
                                                         const OptionInputs& inputs, std::string_view owner) {
  OptionIssues issues;
  OptionValues out;
  for (const auto& [key, input] : inputs) {
    const OptionSpec* spec = nullptr;
    for (const auto& s : specs)
      if (s.key == key) spec = &s;
    if (!spec) {
      issues.push_back({key, "not an option of " + std::string(owner)});
      continue;
    }
    std::string why;
    std::optional<OptionValue> v;
    if (input.from_text) {
      if (auto* text = std::get_if<std::string>(&input.value)) v = FromText(*spec, *text, &why);
      else v = FromTyped(*spec, input.value, &why);
    } else {
      v = FromTyped(*spec, input.value, &why);
    }
    if (!v) {
      issues.push_back({key, why});
      continue;
    }
    if (auto range = CheckRange(*spec, *v)) {
      issues.push_back({key, *range});
      continue;
    }
    out.Set(key, std::move(*v));
  }
  for (const auto& s : specs) {
    if (inputs.count(s.key)) continue;
    if (s.default_value) out.Set(s.key, *s.default_value);
    else if (s.required) issues.push_back({s.key, "required for " + std::string(owner)});
  }
  if (!issues.empty()) return issues;
  return out;
}

std::string FlagFromKey(std::string_view key) {
  std::string f(key);
  for (char& c : f)
    if (c == '_') c = '-';
  return f;
}

std::string KeyFromFlag(std::string_view flag) {
  std::string k(flag);
  for (char& c : k)
    if (c == '-') c = '_';
  return k;
}

}  // namespace ptzcal::drivers
