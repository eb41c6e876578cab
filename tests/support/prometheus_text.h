// A strict reader of the Prometheus text exposition format, version 0.0.4, written from the
// specification (https://prometheus.io/docs/instrumenting/exposition_formats/, "Text format
// details") rather than from our writer, so that tests can check what ptzcald exports without
// promtool. It rejects what the specification rejects: a sample before its family's TYPE, a
// second TYPE or HELP for one family, a family split by another, a bad metric or label name, a bad
// escape, a value Go's ParseFloat would refuse, a repeated label set, and, for histograms, a
// missing +Inf bucket, non-cumulative buckets, or a +Inf bucket that differs from _count.
#pragma once

#include <cmath>
#include <cstdlib>
#include <expected>
#include <map>
#include <set>
#include <string>
#include <string_view>
#include <vector>

namespace ptzcal::testing {

struct PromSample {
  std::string name;  // as written, e.g. ptzcal_loop_latency_seconds_bucket
  std::map<std::string, std::string> labels;
  double value = 0.0;
};

struct PromFamily {
  std::string type = "untyped";
  std::string help;
  bool has_type = false;
  bool has_help = false;
  std::vector<PromSample> samples;
};

struct PromExposition {
  std::map<std::string, PromFamily> families;
  const PromSample* Find(const std::string& name, const std::map<std::string, std::string>& labels = {}) const {
    for (const auto& [_, f] : families)
      for (const auto& s : f.samples)
        if (s.name == name && s.labels == labels) return &s;
    return nullptr;
  }
};

namespace prom_detail {

inline bool IsNameStart(char c, bool colon) {
  return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || c == '_' || (colon && c == ':');
}
inline bool IsNameChar(char c, bool colon) { return IsNameStart(c, colon) || (c >= '0' && c <= '9'); }

inline bool ValidName(std::string_view s, bool colon) {
  if (s.empty() || !IsNameStart(s[0], colon)) return false;
  for (char c : s)
    if (!IsNameChar(c, colon)) return false;
  return true;
}

// Go's strconv.ParseFloat, as the specification asks: decimal or exponent notation, "NaN",
// "+Inf", "-Inf" (and "Inf"), nothing trailing.
inline bool ParseGoFloat(std::string_view s, double* out) {
  if (s == "NaN") {
    *out = std::nan("");
    return true;
  }
  if (s == "+Inf" || s == "Inf") {
    *out = INFINITY;
    return true;
  }
  if (s == "-Inf") {
    *out = -INFINITY;
    return true;
  }
  if (s.empty()) return false;
  for (char c : s)
    if (!((c >= '0' && c <= '9') || c == '.' || c == 'e' || c == 'E' || c == '+' || c == '-')) return false;
  std::string tmp(s);
  char* end = nullptr;
  *out = std::strtod(tmp.c_str(), &end);
  return end == tmp.c_str() + tmp.size();
}

// The family a sample name belongs to, given the families declared so far.
inline std::string FamilyOf(const std::string& name, const std::map<std::string, PromFamily>& families) {
  if (families.count(name)) return name;
  for (std::string_view suffix : {"_bucket", "_sum", "_count"}) {
    if (name.size() > suffix.size() && name.ends_with(suffix)) {
      std::string base = name.substr(0, name.size() - suffix.size());
      auto it = families.find(base);
      if (it != families.end() && (it->second.type == "histogram" || it->second.type == "summary")) return base;
    }
  }
  return name;
}

}  // namespace prom_detail

inline std::expected<PromExposition, std::string> ParsePrometheusText(std::string_view text) {
  using namespace prom_detail;
  PromExposition exp;
  std::set<std::string> closed;  // families that another family's lines have followed
  std::string current;           // the family of the previous line
  std::set<std::string> seen_series;
  auto fail = [](size_t line_no, const std::string& why) {
    return std::unexpected("line " + std::to_string(line_no) + ": " + why);
  };
  auto enter = [&](const std::string& family, size_t line_no) -> std::string {
    if (family != current) {
      if (closed.count(family)) return "family " + family + " is split by another family";
      if (!current.empty()) closed.insert(current);
      current = family;
    }
    (void)line_no;
    return "";
  };
  if (!text.empty() && text.back() != '\n') return fail(0, "the text does not end with a line feed");
  size_t line_no = 0;
  size_t pos = 0;
  while (pos < text.size()) {
    size_t eol = text.find('\n', pos);
    std::string_view line = text.substr(pos, eol - pos);
    pos = eol + 1;
    ++line_no;
    if (line.find_first_not_of(" \t") == std::string_view::npos) continue;
    if (line[0] == '#') {
      // "# HELP name docstring", "# TYPE name type"; any other comment is ignored.
      std::string_view rest = line.substr(1);
      while (!rest.empty() && (rest[0] == ' ' || rest[0] == '\t')) rest.remove_prefix(1);
      const bool help = rest.starts_with("HELP ") || rest.starts_with("HELP\t");
      const bool type = rest.starts_with("TYPE ") || rest.starts_with("TYPE\t");
      if (!help && !type) continue;
      rest.remove_prefix(5);
      while (!rest.empty() && (rest[0] == ' ' || rest[0] == '\t')) rest.remove_prefix(1);
      size_t sp = rest.find_first_of(" \t");
      std::string name(rest.substr(0, sp));
      std::string_view arg = sp == std::string_view::npos ? std::string_view() : rest.substr(sp + 1);
      if (!ValidName(name, true)) return fail(line_no, "bad metric name '" + name + "'");
      if (auto e = enter(name, line_no); !e.empty()) return fail(line_no, e);
      PromFamily& f = exp.families[name];
      if (help) {
        if (f.has_help) return fail(line_no, "second HELP for " + name);
        for (size_t i = 0; i < arg.size(); ++i)
          if (arg[i] == '\\' && (i + 1 >= arg.size() || (arg[i + 1] != '\\' && arg[i + 1] != 'n')))
            return fail(line_no, "bad escape in HELP of " + name);
        f.help = std::string(arg);
        f.has_help = true;
      } else {
        if (f.has_type) return fail(line_no, "second TYPE for " + name);
        if (!f.samples.empty()) return fail(line_no, "TYPE of " + name + " after its samples");
        std::string t(arg);
        while (!t.empty() && (t.back() == ' ' || t.back() == '\t')) t.pop_back();
        if (t != "counter" && t != "gauge" && t != "histogram" && t != "summary" && t != "untyped")
          return fail(line_no, "unknown type '" + t + "' for " + name);
        f.type = t;
        f.has_type = true;
      }
      continue;
    }
    // A sample: name [{labels}] value [timestamp].
    size_t i = 0;
    while (i < line.size() && IsNameChar(line[i], true)) ++i;
    std::string name(line.substr(0, i));
    if (!ValidName(name, true)) return fail(line_no, "bad metric name in '" + std::string(line) + "'");
    PromSample s;
    s.name = name;
    if (i < line.size() && line[i] == '{') {
      ++i;
      while (true) {
        while (i < line.size() && line[i] == ' ') ++i;
        if (i < line.size() && line[i] == '}') {
          ++i;
          break;
        }
        size_t start = i;
        while (i < line.size() && IsNameChar(line[i], false)) ++i;
        std::string label(line.substr(start, i - start));
        if (!ValidName(label, false)) return fail(line_no, "bad label name in '" + std::string(line) + "'");
        if (i >= line.size() || line[i] != '=') return fail(line_no, "expected '=' after label " + label);
        ++i;
        if (i >= line.size() || line[i] != '"') return fail(line_no, "expected '\"' for label " + label);
        ++i;
        std::string value;
        bool closed_quote = false;
        while (i < line.size()) {
          char c = line[i++];
          if (c == '"') {
            closed_quote = true;
            break;
          }
          if (c == '\\') {
            if (i >= line.size()) return fail(line_no, "dangling escape");
            char e = line[i++];
            if (e == '\\') value += '\\';
            else if (e == '"') value += '"';
            else if (e == 'n') value += '\n';
            else return fail(line_no, std::string("bad escape \\") + e);
          } else {
            value += c;
          }
        }
        if (!closed_quote) return fail(line_no, "unterminated label value");
        if (s.labels.count(label)) return fail(line_no, "label " + label + " twice");
        s.labels[label] = value;
        while (i < line.size() && line[i] == ' ') ++i;
        if (i < line.size() && line[i] == ',') {
          ++i;
          continue;
        }
        if (i < line.size() && line[i] == '}') {
          ++i;
          break;
        }
        return fail(line_no, "expected ',' or '}' in '" + std::string(line) + "'");
      }
    }
    if (i >= line.size() || (line[i] != ' ' && line[i] != '\t')) return fail(line_no, "expected a value");
    while (i < line.size() && (line[i] == ' ' || line[i] == '\t')) ++i;
    size_t vend = line.find_first_of(" \t", i);
    std::string_view value = line.substr(i, vend == std::string_view::npos ? std::string_view::npos : vend - i);
    if (!ParseGoFloat(value, &s.value)) return fail(line_no, "bad value '" + std::string(value) + "'");
    if (vend != std::string_view::npos) {
      std::string_view ts = line.substr(vend);
      while (!ts.empty() && (ts[0] == ' ' || ts[0] == '\t')) ts.remove_prefix(1);
      while (!ts.empty() && (ts.back() == ' ' || ts.back() == '\t')) ts.remove_suffix(1);
      if (!ts.empty()) {
        size_t k = ts[0] == '-' ? 1 : 0;
        if (k == ts.size()) return fail(line_no, "bad timestamp");
        for (; k < ts.size(); ++k)
          if (ts[k] < '0' || ts[k] > '9') return fail(line_no, "bad timestamp '" + std::string(ts) + "'");
      }
    }
    const std::string family = FamilyOf(name, exp.families);
    if (auto e = enter(family, line_no); !e.empty()) return fail(line_no, e);
    PromFamily& f = exp.families[family];
    if (f.type == "histogram") {
      if (name == family) return fail(line_no, "histogram " + family + " has a bare sample");
      if (name.ends_with("_bucket") && !s.labels.count("le")) return fail(line_no, "bucket without le");
    } else if (name != family) {
      return fail(line_no, "sample " + name + " does not belong to a declared family");
    }
    std::string series = name;
    for (const auto& [k, v] : s.labels) series += "\x1f" + k + "=" + v;
    if (!seen_series.insert(series).second) return fail(line_no, "repeated series " + name);
    f.samples.push_back(std::move(s));
  }
  // Histogram rules: per label set (without le), buckets cumulative in le order, a +Inf bucket
  // equal to _count, and a _sum and a _count.
  for (const auto& [name, f] : exp.families) {
    if (f.type != "histogram") continue;
    std::map<std::string, std::vector<std::pair<double, double>>> buckets;
    std::map<std::string, double> counts;
    std::set<std::string> sums;
    for (const auto& s : f.samples) {
      auto labels = s.labels;
      std::string le;
      if (auto it = labels.find("le"); it != labels.end()) {
        le = it->second;
        labels.erase(it);
      }
      std::string key;
      for (const auto& [k, v] : labels) key += k + "=" + v + ",";
      if (s.name == name + "_bucket") {
        double bound = 0;
        if (!ParseGoFloat(le, &bound)) return std::unexpected(name + ": bad le '" + le + "'");
        buckets[key].push_back({bound, s.value});
      } else if (s.name == name + "_count") {
        counts[key] = s.value;
      } else if (s.name == name + "_sum") {
        sums.insert(key);
      }
    }
    for (auto& [key, b] : buckets) {
      for (size_t k = 1; k < b.size(); ++k) {
        if (!(b[k].first > b[k - 1].first)) return std::unexpected(name + ": le not increasing");
        if (b[k].second < b[k - 1].second) return std::unexpected(name + ": buckets not cumulative");
      }
      if (b.empty() || !std::isinf(b.back().first)) return std::unexpected(name + ": no +Inf bucket");
      if (!counts.count(key)) return std::unexpected(name + ": no _count");
      if (counts[key] != b.back().second) return std::unexpected(name + ": +Inf bucket differs from _count");
      if (!sums.count(key)) return std::unexpected(name + ": no _sum");
    }
  }
  return exp;
}

}  // namespace ptzcal::testing
