// The configuration's [ptz] and [frames] against the driver table: each refusal names the TOML
// key (as `ptzcald --check-config` prints it), every example of docs/config.md is accepted and
// builds, the option tables of docs/config.md are the driver table's, and each driver template
// of the example configuration in systemd/ is valid.
#include <gtest/gtest.h>

#include <fstream>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "daemon/core/config.h"
#include "daemon/ptzcald/hardware.h"
#include "drivers/registry/registry.h"

namespace ptzcal::daemon {
namespace {

std::string ReadSource(const std::string& relative) {
  std::ifstream f(std::string(PTZCAL_SOURCE_DIR) + "/" + relative);
  std::stringstream s;
  s << f.rdbuf();
  return s.str();
}

// Every ```toml block of a Markdown text.
std::vector<std::string> TomlBlocks(const std::string& markdown) {
  std::vector<std::string> blocks;
  size_t pos = 0;
  while ((pos = markdown.find("```toml\n", pos)) != std::string::npos) {
    pos += 8;
    const size_t end = markdown.find("```", pos);
    if (end == std::string::npos) break;
    blocks.push_back(markdown.substr(pos, end - pos));
    pos = end + 3;
  }
  return blocks;
}

struct Refusal {
  const char* what;
  const char* toml;
  const char* key;  // the TOML key the message must name
};

// What start-up refuses, --check-config refuses, naming the key the operator must fix.
TEST(ConfigDrivers, RefusalsNameTheTomlKey) {
  const Refusal cases[] = {
      {"unknown driver option", "[ptz]\ndriver = \"cia402\"\ncan_if = \"can0\"\npan_node = 5\ntilt_node = 6\n"
                                "pan_counts_per_deg = 100\ntilt_counts_per_deg = 100\n[frames]\nsource = \"v4l2\"\n"
                                "device = \"/dev/video0\"\n",
       "ptz.can_if"},
      {"wrong type", "[ptz]\ndriver = \"pelco-d\"\ndevice = \"/dev/ttyUSB0\"\nbaud = \"abc\"\n[frames]\nsource = \"v4l2\"\n"
                     "device = \"/dev/video0\"\n",
       "ptz.baud"},
      {"out of range", "[ptz]\ndriver = \"visca\"\ndevice = \"/dev/ttyUSB0\"\naddress = 9\n[frames]\nsource = \"v4l2\"\n"
                       "device = \"/dev/video0\"\n",
       "ptz.address"},
      {"not a choice", "[ptz]\ndriver = \"pelco-d\"\ndevice = \"/dev/ttyUSB0\"\nrs485 = \"maybe\"\n[frames]\n"
                       "source = \"v4l2\"\ndevice = \"/dev/video0\"\n",
       "ptz.rs485"},
      {"a baud rate termios lacks", "[ptz]\ndriver = \"visca\"\ndevice = \"/dev/ttyUSB0\"\nbaud = 12345\n[frames]\n"
                                    "source = \"v4l2\"\ndevice = \"/dev/video0\"\n",
       "ptz.baud"},
      {"real head, mock frames", "[ptz]\ndriver = \"visca\"\ndevice = \"/dev/ttyUSB0\"\n[frames]\nsource = \"mock\"\n",
       "frames.source"},
      {"real head, no [frames]", "[ptz]\ndriver = \"pelco-d\"\ndevice = \"/dev/ttyUSB0\"\n", "frames.source"},
      {"missing required option", "[ptz]\ndriver = \"cia402\"\npan_node = 5\npan_counts_per_deg = 100\n"
                                  "tilt_counts_per_deg = 100\n[frames]\nsource = \"v4l2\"\ndevice = \"/dev/video0\"\n",
       "ptz.tilt_node"},
      {"missing device", "[ptz]\ndriver = \"uvc\"\n[frames]\nsource = \"v4l2\"\ndevice = \"/dev/video0\"\n", "ptz.device"},
      {"missing frames device", "[frames]\nsource = \"v4l2\"\n", "frames.device"},
      {"frame option of another source", "[frames]\nsource = \"mock\"\nwidth = 800\n", "frames.width"},
      {"bad pixel format", "[frames]\nsource = \"v4l2\"\ndevice = \"/dev/video0\"\nformat = \"JPEG2000\"\n", "frames.format"},
      {"same node twice", "[ptz]\ndriver = \"cia402\"\npan_node = 5\ntilt_node = 5\npan_counts_per_deg = 100\n"
                          "tilt_counts_per_deg = 100\n[frames]\nsource = \"v4l2\"\ndevice = \"/dev/video0\"\n",
       "ptz.tilt_node"},
      {"direction 0", "[ptz]\ndriver = \"uvc\"\ndevice = \"/dev/video0\"\npan_dir = 0\n[frames]\nsource = \"v4l2\"\n"
                      "device = \"/dev/video0\"\n",
       "ptz.pan_dir"},
      {"simulate and a device", "[ptz]\ndriver = \"visca\"\nsimulate = \"visca\"\ndevice = \"/dev/ttyUSB0\"\n", "ptz.device"},
      {"simulate another protocol", "[ptz]\ndriver = \"visca\"\nsimulate = \"pelco-d\"\n", "ptz.simulate"},
      {"simulate on a driver without a simulation", "[ptz]\ndriver = \"visca-ip\"\nhost = \"10.0.0.2\"\n"
                                                    "simulate = \"visca\"\n[frames]\nsource = \"v4l2\"\n"
                                                    "device = \"/dev/video0\"\n",
       "ptz.simulate"},
      {"unknown driver", "[ptz]\ndriver = \"telepathy\"\n", "ptz.driver"},
      {"unknown frame source", "[frames]\nsource = \"dream\"\n", "frames.source"},
      {"a table as an option", "[ptz]\ndriver = \"mock\"\n[ptz.extra]\nx = 1\n", "ptz.extra"},
  };
  for (const Refusal& k : cases) {
    auto c = ParseConfig(k.toml, "t.toml");
    ASSERT_FALSE(c) << k.what;
    EXPECT_NE(c.error().find(std::string("t.toml: ") + k.key + ":"), std::string::npos) << k.what << ": " << c.error();
    EXPECT_EQ(c.error().find("--"), std::string::npos) << "a command-line spelling in: " << c.error();
  }
}

TEST(ConfigDrivers, WrongTypeSaysWhatWasExpected) {
  auto c = ParseConfig("[ptz]\ndriver = \"pelco-d\"\ndevice = \"/dev/ttyUSB0\"\nbaud = \"abc\"\n[frames]\n"
                       "source = \"v4l2\"\ndevice = \"/dev/video0\"\n",
                       "t.toml");
  ASSERT_FALSE(c);
  EXPECT_EQ(c.error(), "t.toml: ptz.baud: expected an integer, got string");
}

TEST(ConfigDrivers, ValuesAreTypedWithDefaultsFilledIn) {
  auto c = ParseConfig("[ptz]\ndriver = \"cia402\"\npan_node = 5\ntilt_node = 6\npan_counts_per_deg = 100\n"
                       "tilt_counts_per_deg = 250.5\n[frames]\nsource = \"v4l2\"\ndevice = \"/dev/video3\"\n",
                       "t.toml");
  ASSERT_TRUE(c) << c.error();
  EXPECT_EQ(c->ptz.options.Integer("pan_node"), 5);
  EXPECT_DOUBLE_EQ(c->ptz.options.Number("pan_counts_per_deg"), 100.0);  // an integer where a number is declared
  EXPECT_DOUBLE_EQ(c->ptz.options.Number("tilt_counts_per_deg"), 250.5);
  EXPECT_EQ(c->ptz.options.String("can_interface"), "can0");
  EXPECT_EQ(c->ptz.options.Integer("heartbeat_ms"), 100);
  EXPECT_EQ(c->frames.options.Integer("width"), 640);
}

// A device that is absent is not a configuration error: the daemon starts and reports it.
TEST(ConfigDrivers, AbsentDevicesStillBuild) {
  auto c = ParseConfig("[ptz]\ndriver = \"cia402\"\ncan_interface = \"can7\"\npan_node = 5\ntilt_node = 6\n"
                       "pan_counts_per_deg = 100\ntilt_counts_per_deg = 100\n[frames]\nsource = \"v4l2\"\n"
                       "device = \"/dev/video97\"\n",
                       "t.toml");
  ASSERT_TRUE(c) << c.error();
  auto hw = MakeHardware(*c);
  ASSERT_TRUE(hw) << hw.error().ToString();
  EXPECT_EQ(hw->worker->ptz_name().find("cia402"), 0u) << hw->worker->ptz_name();
}

TEST(ConfigDrivers, EveryExampleOfTheDocumentationIsAccepted) {
  const std::string doc = ReadSource("docs/config.md");
  const auto blocks = TomlBlocks(doc);
  ASSERT_GE(blocks.size(), drivers::PtzDriverTable().size()) << "an example per driver";
  std::set<std::string> drivers_shown;
  for (const auto& b : blocks) {
    auto c = ParseConfig(b, "docs/config.md example");
    ASSERT_TRUE(c) << b << "\n" << c.error();
    drivers_shown.insert(c->ptz.driver);
    auto hw = MakeHardware(*c);  // what --check-config runs after parsing
    EXPECT_TRUE(hw) << b << "\n" << hw.error().ToString();
  }
  for (const auto* spec : drivers::PtzDriverTable())
    EXPECT_TRUE(drivers_shown.count(spec->name)) << "no example in docs/config.md for driver " << spec->name;
}

// The option tables of docs/config.md are the driver table's own (FormatOptionsMarkdown), so the
// documentation cannot drift from what the daemon accepts.
TEST(ConfigDrivers, DocumentationTablesAreTheDriverTable) {
  const std::string doc = ReadSource("docs/config.md");
  for (const auto* spec : drivers::PtzDriverTable()) {
    const std::string heading = "### `driver = \"" + spec->name + "\"`";
    const size_t at = doc.find(heading);
    ASSERT_NE(at, std::string::npos) << "docs/config.md has no section " << heading;
    const auto options = drivers::PtzDriverOptions(*spec);
    if (options.empty()) continue;
    const std::string table = drivers::FormatOptionsMarkdown(options);
    EXPECT_NE(doc.find(table, at), std::string::npos) << "docs/config.md " << heading << " should hold:\n" << table;
  }
  for (const auto* spec : drivers::FrameSourceTable()) {
    const std::string heading = "### `source = \"" + spec->name + "\"`";
    const size_t at = doc.find(heading);
    ASSERT_NE(at, std::string::npos) << "docs/config.md has no section " << heading;
    if (spec->options.empty()) continue;
    const std::string table = drivers::FormatOptionsMarkdown(spec->options);
    EXPECT_NE(doc.find(table, at), std::string::npos) << "docs/config.md " << heading << " should hold:\n" << table;
  }
}

// The example configuration installed with the unit is valid, and carries a template for every
// driver ("# template: NAME" ... up to the next blank line, commented out), each valid alone.
TEST(ConfigDrivers, SystemdExampleHasAValidTemplateForEveryDriver) {
  const std::string example = ReadSource("systemd/ptzcald.toml");
  auto whole = ParseConfig(example, "ptzcald.toml");
  ASSERT_TRUE(whole) << whole.error();
  for (const auto* spec : drivers::PtzDriverTable()) {
    const std::string marker = "# template: " + spec->name + "\n";
    const size_t at = example.find(marker);
    ASSERT_NE(at, std::string::npos) << "no template for driver " << spec->name;
    const size_t end = example.find("\n\n", at);
    std::istringstream lines(example.substr(at + marker.size(), end - at - marker.size()));
    std::string line, toml;
    while (std::getline(lines, line)) {
      ASSERT_EQ(line.rfind("# ", 0), 0u) << "template lines are commented out: " << line;
      toml += line.substr(2) + "\n";
    }
    auto c = ParseConfig(toml, "template " + spec->name);
    ASSERT_TRUE(c) << toml << c.error();
    EXPECT_EQ(c->ptz.driver, spec->name);
  }
}

}  // namespace
}  // namespace ptzcal::daemon
