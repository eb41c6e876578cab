#include "tools/ptzcal/command.h"

#include <algorithm>
#include <charconv>
#include <cmath>

namespace ptzcal::tools {

std::map<std::string, Command>& CommandRegistry() {
  static std::map<std::string, Command> registry;
  return registry;
}

RegisterCommand::RegisterCommand(std::string name, std::string summary, CommandFn fn) {
  CommandRegistry()[name] = Command{name, std::move(summary), std::move(fn)};
}

ArgParser::ArgParser(std::vector<std::string> flags, std::vector<std::string> options)
    : flags_(std::move(flags)), options_(std::move(options)) {}

std::optional<std::string> ArgParser::Parse(std::span<const std::string> args) {
  auto contains = [](const std::vector<std::string>& v, const std::string& s) {
    return std::find(v.begin(), v.end(), s) != v.end();
  };
  bool options_done = false;
  for (size_t i = 0; i < args.size(); ++i) {
    const std::string& a = args[i];
    if (options_done || a.size() < 3 || a.rfind("--", 0) != 0) {
      if (a == "--") {
        options_done = true;
        continue;
      }
      positionals_.push_back(a);
      continue;
    }
    std::string name = a.substr(2);
    std::optional<std::string> value;
    if (auto eq = name.find('='); eq != std::string::npos) {
      value = name.substr(eq + 1);
      name = name.substr(0, eq);
    }
    if (contains(flags_, name)) {
      if (value) return "option --" + name + " takes no value";
      values_[name].push_back("");
    } else if (contains(options_, name)) {
      if (!value) {
        if (i + 1 >= args.size()) return "option --" + name + " needs a value";
        value = args[++i];
      }
      values_[name].push_back(*value);
    } else {
      return "unknown option --" + name;
    }
  }
  return std::nullopt;
}

bool ArgParser::Has(std::string_view name) const { return values_.find(name) != values_.end(); }

std::optional<std::string> ArgParser::Get(std::string_view name) const {
  auto it = values_.find(name);
  if (it == values_.end() || it->second.empty()) return std::nullopt;
  return it->second.back();
}

std::vector<std::string> ArgParser::GetAll(std::string_view name) const {
  auto it = values_.find(name);
  return it == values_.end() ? std::vector<std::string>{} : it->second;
}

std::optional<std::string> ArgParser::GetDouble(std::string_view name, double* out) const {
  auto v = Get(name);
  if (!v) return std::nullopt;
  const char* b = v->data();
  const char* e = b + v->size();
  auto [p, ec] = std::from_chars(b, e, *out);
  if (ec != std::errc() || p != e || !std::isfinite(*out))
    return "option --" + std::string(name) + ": '" + *v + "' is not a number";
  return std::nullopt;
}

std::optional<std::string> ArgParser::GetInt(std::string_view name, long* out) const {
  auto v = Get(name);
  if (!v) return std::nullopt;
  const char* b = v->data();
  const char* e = b + v->size();
  int base = 10;
  if (v->size() > 2 && (*v)[0] == '0' && ((*v)[1] == 'x' || (*v)[1] == 'X')) {
    b += 2;
    base = 16;
  }
  auto [p, ec] = std::from_chars(b, e, *out, base);
  if (ec != std::errc() || p != e) return "option --" + std::string(name) + ": '" + *v + "' is not an integer";
  return std::nullopt;
}

}  // namespace ptzcal::tools
