// The `ptzcal` command-line tool: one binary, one subcommand per file (cmd_<name>.cpp), each
// registering itself here, so adding a subcommand touches no shared list.
#pragma once

#include <functional>
#include <map>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

namespace ptzcal::tools {

// Exit codes shared by every subcommand (documented in docs/cli.md).
inline constexpr int kExitOk = 0;
inline constexpr int kExitFailure = 1;  // the work failed (a solver error, a device error)
inline constexpr int kExitUsage = 2;    // bad command line or malformed input file

using CommandFn = std::function<int(std::span<const std::string> args)>;

struct Command {
  std::string name;
  std::string summary;  // one line for `ptzcal --help`
  CommandFn run;
};

std::map<std::string, Command>& CommandRegistry();

struct RegisterCommand {
  RegisterCommand(std::string name, std::string summary, CommandFn fn);
};

// A small getopt-like parser: --flag, --key value, --key=value, positionals; "--" ends options.
// Unknown options are an error, so a typo never silently changes a calibration.
class ArgParser {
 public:
  // flags: options without a value; options: options taking a value (may repeat).
  ArgParser(std::vector<std::string> flags, std::vector<std::string> options);

  // Returns an error message, or nothing on success.
  std::optional<std::string> Parse(std::span<const std::string> args);

  bool Has(std::string_view name) const;
  std::optional<std::string> Get(std::string_view name) const;  // last occurrence
  std::vector<std::string> GetAll(std::string_view name) const;
  const std::vector<std::string>& Positionals() const { return positionals_; }

  // Numeric access with a message naming the option on failure.
  std::optional<std::string> GetDouble(std::string_view name, double* out) const;
  std::optional<std::string> GetInt(std::string_view name, long* out) const;

 private:
  std::vector<std::string> flags_;
  std::vector<std::string> options_;
  std::map<std::string, std::vector<std::string>, std::less<>> values_;
  std::vector<std::string> positionals_;
};

}  // namespace ptzcal::tools
