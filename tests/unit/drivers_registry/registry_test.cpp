// The driver table itself: every entry is well formed (names unique, keys snake_case and
// documented, defaults valid by their own declaration), values written as command-line text are
// parsed by the declared type, and the makers keep the drivers' typed errors and never open a
// device.
#include <gtest/gtest.h>

#include <cctype>
#include <set>
#include <variant>

#include "drivers/registry/registry.h"
#include "drivers/sim/sim_device.h"

namespace ptzcal::drivers {
namespace {

bool SnakeCase(const std::string& key) {
  if (key.empty() || !std::islower(static_cast<unsigned char>(key[0]))) return false;
  for (char c : key)
    if (!(std::islower(static_cast<unsigned char>(c)) || std::isdigit(static_cast<unsigned char>(c)) || c == '_'))
      return false;
  return true;
}

void CheckDeclarations(const std::string& owner, const std::vector<OptionSpec>& options) {
  std::set<std::string> keys;
  for (const auto& o : options) {
    EXPECT_TRUE(SnakeCase(o.key)) << owner << ": " << o.key;
    EXPECT_TRUE(keys.insert(o.key).second) << owner << " declares " << o.key << " twice";
    EXPECT_FALSE(o.doc.empty()) << owner << "." << o.key << " has no documentation";
    EXPECT_FALSE(o.required && o.default_value) << owner << "." << o.key << " is required and has a default";
    if (o.default_value) {
      // The default must pass the option's own type, range and choices.
      OptionInputs in{{o.key, OptionInput{*o.default_value}}};
      auto v = ValidateOptions({o}, in, owner);
      EXPECT_TRUE(std::holds_alternative<OptionValues>(v)) << owner << "." << o.key << " default "
                                                           << FormatDefault(o) << " is not valid";
    }
  }
}

TEST(DriverTable, EntriesAreWellFormed) {
  std::set<std::string> names;
  for (const auto* spec : PtzDriverTable()) {
    EXPECT_TRUE(names.insert(spec->name).second) << spec->name;
    EXPECT_FALSE(spec->summary.empty()) << spec->name;
    EXPECT_NE(spec->make, nullptr) << spec->name;
    CheckDeclarations("driver '" + spec->name + "'", PtzDriverOptions(*spec));
    EXPECT_EQ(FindPtzDriver(spec->name), spec);
  }
  for (const auto* spec : FrameSourceTable()) {
    EXPECT_NE(spec->make, nullptr) << spec->name;
    CheckDeclarations("frame source '" + spec->name + "'", spec->options);
    EXPECT_EQ(FindFrameSource(spec->name), spec);
  }
  EXPECT_EQ(FindPtzDriver("telepathy"), nullptr);
}

// `simulate` is declared once (drivers/sim) and offered by exactly the serial drivers.
TEST(DriverTable, SimulateIsTheSerialDriversOption) {
  for (const auto* spec : PtzDriverTable()) {
    int n = 0;
    for (const auto& o : PtzDriverOptions(*spec)) n += o.key == "simulate";
    EXPECT_EQ(n, spec->name == "pelco-d" || spec->name == "visca" ? 1 : 0) << spec->name;
  }
}

TEST(DriverOptions, FlagsAndKeysMapOneToOne) {
  EXPECT_EQ(FlagFromKey("pan_node"), "pan-node");
  EXPECT_EQ(KeyFromFlag("pan-counts-per-deg"), "pan_counts_per_deg");
  for (const auto* spec : PtzDriverTable())
    for (const auto& o : PtzDriverOptions(*spec)) EXPECT_EQ(KeyFromFlag(FlagFromKey(o.key)), o.key);
}

TEST(DriverOptions, CommandLineTextIsParsedByTheDeclaredType) {
  const PtzDriverSpec& cia = *FindPtzDriver("cia402");
  OptionInputs in{{"pan_node", {OptionValue(std::string("5")), true}},
                  {"tilt_node", {OptionValue(std::string("6")), true}},
                  {"pan_counts_per_deg", {OptionValue(std::string("1000.5")), true}},
                  {"tilt_counts_per_deg", {OptionValue(std::string("1e3")), true}}};
  auto v = ValidatePtzOptions(cia, in);
  ASSERT_TRUE(std::holds_alternative<OptionValues>(v));
  const auto& values = std::get<OptionValues>(v);
  EXPECT_EQ(values.Integer("pan_node"), 5);
  EXPECT_DOUBLE_EQ(values.Number("pan_counts_per_deg"), 1000.5);
  EXPECT_DOUBLE_EQ(values.Number("tilt_counts_per_deg"), 1000.0);

  in["pan_node"] = {OptionValue(std::string("5x")), true};
  auto bad = ValidatePtzOptions(cia, in);
  ASSERT_TRUE(std::holds_alternative<OptionIssues>(bad));
  const auto& issues = std::get<OptionIssues>(bad);
  ASSERT_EQ(issues.size(), 1u);
  EXPECT_EQ(issues[0].key, "pan_node");
  EXPECT_EQ(issues[0].message, "expected an integer, got '5x'");
}

// A typed TOML value is not reinterpreted: a string where an integer is declared is refused.
TEST(DriverOptions, TypedValuesKeepTheirType) {
  const PtzDriverSpec& pelco = *FindPtzDriver("pelco-d");
  OptionInputs in{{"device", {OptionValue(std::string("/dev/ttyS0"))}}, {"baud", {OptionValue(std::string("9600"))}}};
  auto v = ValidatePtzOptions(pelco, in);
  ASSERT_TRUE(std::holds_alternative<OptionIssues>(v));
  EXPECT_EQ(std::get<OptionIssues>(v)[0].key, "baud");
  EXPECT_EQ(std::get<OptionIssues>(v)[0].message, "expected an integer, got string");
}

// A maker's failure is the driver's typed error, not a string.
TEST(DriverMakers, ErrorsStayTyped) {
  OptionValues o;
  o.Set("device", std::string("/dev/ttyS0"));
  o.Set("baud", int64_t{2400});
  o.Set("framing", std::string("9Z9"));  // what validation would have refused
  o.Set("rs485", std::string("off"));
  o.Set("address", int64_t{1});
  o.Set("model", std::string("generic"));
  auto made = MakePtzBackend(*FindPtzDriver("pelco-d"), o, DriverContext{});
  ASSERT_FALSE(made);
  EXPECT_EQ(made.error().code, Errc::kInvalidArgument);
}

// Every driver is built from validated options with its device absent, and nothing is opened.
TEST(DriverMakers, BuildWithoutOpening) {
  const std::map<std::string, OptionInputs> minimal = {
      {"mock", {}},
      {"pelco-d", {{"device", {OptionValue(std::string("/dev/ttyPTZCAL_NONE"))}}}},
      {"visca", {{"device", {OptionValue(std::string("/dev/ttyPTZCAL_NONE"))}}}},
      {"visca-ip", {{"host", {OptionValue(std::string("127.0.0.1"))}}}},
      {"uvc", {{"device", {OptionValue(std::string("/dev/video97"))}}}},
      {"cia402", {{"can_interface", {OptionValue(std::string("can7"))}},
                  {"pan_node", {OptionValue(int64_t{5})}},
                  {"tilt_node", {OptionValue(int64_t{6})}},
                  {"pan_counts_per_deg", {OptionValue(100.0)}},
                  {"tilt_counts_per_deg", {OptionValue(100.0)}}}},
      {"onvif", {{"url", {OptionValue(std::string("http://127.0.0.1:1/onvif/device_service"))}}}},
  };
  for (const auto* spec : PtzDriverTable()) {
    ASSERT_TRUE(minimal.count(spec->name)) << "add a case for driver " << spec->name;
    auto v = ValidatePtzOptions(*spec, minimal.at(spec->name));
    ASSERT_TRUE(std::holds_alternative<OptionValues>(v)) << spec->name;
    auto made = MakePtzBackend(*spec, std::get<OptionValues>(v), DriverContext{});
    ASSERT_TRUE(made) << spec->name << ": " << made.error().ToString();
    ASSERT_TRUE(made->driver);
    EXPECT_FALSE(made->driver->IsOpen()) << spec->name;
    EXPECT_EQ(static_cast<bool>(made->true_pose), spec->name == "mock") << spec->name;
  }
}

TEST(DriverMakers, SimulateStartsTheCameraTheDriverTalksTo) {
  auto v = ValidatePtzOptions(*FindPtzDriver("visca"), {{"simulate", {OptionValue(std::string("visca"))}}});
  ASSERT_TRUE(std::holds_alternative<OptionValues>(v));
  EXPECT_FALSE(std::get<OptionValues>(v).Has("device")) << "the simulated camera provides it";
  auto made = MakePtzBackend(*FindPtzDriver("visca"), std::get<OptionValues>(v), DriverContext{});
  ASSERT_TRUE(made) << made.error().ToString();
  ASSERT_TRUE(made->simulated);
  ASSERT_TRUE(made->true_pose);
  ASSERT_TRUE(made->driver->Open()) << "the driver reaches the simulated camera on its pty";
  AbsoluteMove move;
  move.pan_deg = 20.0;
  move.tilt_deg = -5.0;
  ASSERT_TRUE(made->driver->MoveAbsolute(move));
  ASSERT_TRUE(made->driver->WaitIdle(10000));
  EXPECT_NEAR(made->true_pose().pan_deg, 20.0, 0.1);
  EXPECT_NEAR(made->true_pose().tilt_deg, -5.0, 0.1);
}

}  // namespace
}  // namespace ptzcal::drivers
