// Typed driver options: how a backend declares, beside its code, the options it takes (a
// snake_case key, a type, a range or the allowed choices, a default and one line of
// documentation), and the one validator that turns what a user wrote -- a TOML value in
// ptzcald.toml, or a word on the `ptzcal ptz` command line -- into values of those types. The
// driver table (drivers/registry/registry.h) is a list of such declarations, in the manner of
// gpsd's driver table; the daemon's configuration, the command line and the documentation all
// read it, so a key means the same thing everywhere.
//
// Validation never touches a device: a configuration can be checked before anything opens.
#pragma once

#include <cstdint>
#include <limits>
#include <map>
#include <optional>
#include <string>
#include <string_view>
#include <variant>
#include <vector>

namespace ptzcal::drivers {

class Clock;
class SerialIo;
class CanIo;
class V4l2Io;
struct MockPtzOptions;
struct SyntheticCamera;

// kNumberRange: an interval [min, max] of numbers (TOML `key = [-170, 170]`, command line
// `--key -170,170`), each end within the option's range, min < max.
enum class OptionType { kString, kInteger, kNumber, kBoolean, kNumberRange };

std::string_view ToString(OptionType type);

struct NumberRange {
  double min = 0.0;
  double max = 0.0;
  bool operator==(const NumberRange&) const = default;
};

// One value of a declared type. Integers are int64_t, numbers double.
using OptionValue = std::variant<bool, int64_t, double, std::string, NumberRange>;

struct OptionSpec {
  std::string key;  // snake_case; the command line spells it --key-with-dashes
  OptionType type = OptionType::kString;
  std::string doc;  // one line
  std::optional<OptionValue> default_value;
  bool required = false;
  // Inclusive range of an integer or a number.
  double min = -std::numeric_limits<double>::infinity();
  double max = std::numeric_limits<double>::infinity();
  // The allowed values of a string option (empty: any string).
  std::vector<std::string> choices;
};

// Declarations read as what they are: IntegerOption("baud", "line speed", 9600, 2400, 115200).
OptionSpec StringOption(std::string key, std::string doc, std::string default_value,
                        std::vector<std::string> choices = {});
OptionSpec RequiredString(std::string key, std::string doc);
OptionSpec OptionalString(std::string key, std::string doc, std::vector<std::string> choices = {});
OptionSpec IntegerOption(std::string key, std::string doc, int64_t default_value, double min, double max);
OptionSpec RequiredInteger(std::string key, std::string doc, double min, double max);
OptionSpec NumberOption(std::string key, std::string doc, double default_value, double min, double max);
OptionSpec RequiredNumber(std::string key, std::string doc, double min, double max);
OptionSpec BooleanOption(std::string key, std::string doc, bool default_value);
// A range option with no default (absent unless given); each end within [min, max].
OptionSpec OptionalNumberRange(std::string key, std::string doc, double min, double max);

// A documentation-ready description of the value: "integer 1..255", "one of off, kernel, echo".
std::string DescribeValue(const OptionSpec& spec);
// The default as written in TOML ("9600", "\"8N1\"", "false"), or "" when there is none.
std::string FormatDefault(const OptionSpec& spec);
std::string FormatValue(const OptionValue& value);

// What a user wrote for one option: a typed TOML value, or command-line text that is parsed by the
// option's type (--baud 9600).
struct OptionInput {
  OptionValue value;
  bool from_text = false;
};
using OptionInputs = std::map<std::string, OptionInput, std::less<>>;

// One problem, naming the option by its key; the caller prefixes it the way its user spells it
// ("ptz.baud" in a configuration, "--baud" on a command line).
struct OptionIssue {
  std::string key;
  std::string message;
};
using OptionIssues = std::vector<OptionIssue>;

// Validated options: every value has its declared type and lies in its range; options with a
// default are always present.
class OptionValues {
 public:
  bool Has(std::string_view key) const { return values_.find(key) != values_.end(); }
  // Typed access to a validated value; the fallback is returned when the key is absent.
  std::string String(std::string_view key, std::string fallback = "") const;
  int64_t Integer(std::string_view key, int64_t fallback = 0) const;
  double Number(std::string_view key, double fallback = 0.0) const;
  bool Boolean(std::string_view key, bool fallback = false) const;
  std::optional<NumberRange> Range(std::string_view key) const;
  void Set(std::string key, OptionValue value) { values_[std::move(key)] = std::move(value); }
  void Erase(std::string_view key);
  const std::map<std::string, OptionValue, std::less<>>& values() const { return values_; }
  bool operator==(const OptionValues&) const = default;

 private:
  std::map<std::string, OptionValue, std::less<>> values_;
};

// Checks every input against `specs`: an unknown key, a value of another type, a value outside its
// range or choices, a missing required option. `owner` names the backend in messages ("driver
// 'cia402'"). Defaults are filled in.
std::variant<OptionValues, OptionIssues> ValidateOptions(const std::vector<OptionSpec>& specs,
                                                         const OptionInputs& inputs, std::string_view owner);

// The command-line spelling of a key and back: pan_node <-> pan-node. The one place the two meet.
std::string FlagFromKey(std::string_view key);
std::string KeyFromFlag(std::string_view flag);

// What the makers of the driver table may use besides the options: the clock the timeouts run on
// and the system-call interfaces (nullptr: the real system calls), so that tests put fakes behind
// the very drivers the configuration builds; and the mock's own settings (the [mock] section of
// ptzcald.toml), which the mock head and the synthetic frames read.
struct DriverContext {
  Clock* clock = nullptr;  // nullptr: MonotonicClock()
  SerialIo* serial_io = nullptr;
  CanIo* can_io = nullptr;
  V4l2Io* v4l2_io = nullptr;
  const MockPtzOptions* mock_head = nullptr;     // nullptr: MockPtzOptions{}
  const SyntheticCamera* mock_camera = nullptr;  // nullptr: SyntheticCamera{}
};

}  // namespace ptzcal::drivers
