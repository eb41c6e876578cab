// `ptzcal ptz` reads the same driver table as ptzcald: its flags are the [ptz] keys with - for _
// (mapped in one place, drivers::FlagFromKey), checked by the same validation, and its --help is
// generated from the table.
#include <gtest/gtest.h>

#include <sys/wait.h>

#include <cstdio>
#include <string>

#include "drivers/registry/registry.h"
#include "tools/onvif_sim/onvif_sim_server.h"

namespace ptzcal {
namespace {

struct CliRun {
  int status = -1;
  std::string output;  // stdout and stderr
};

CliRun Ptzcal(const std::string& args) {
  const std::string cmd = std::string(PTZCAL_BINARY_DIR) + "/tools/ptzcal/ptzcal " + args + " 2>&1";
  CliRun r;
  FILE* p = popen(cmd.c_str(), "r");
  char buf[4096];
  while (p && fgets(buf, sizeof buf, p)) r.output += buf;
  const int s = p ? pclose(p) : -1;
  r.status = WIFEXITED(s) ? WEXITSTATUS(s) : -1;
  return r;
}

TEST(CliPtz, HelpListsEveryOptionOfTheTable) {
  const CliRun r = Ptzcal("ptz --help");
  ASSERT_EQ(r.status, 0) << r.output;
  for (const auto* spec : drivers::PtzDriverTable()) {
    EXPECT_NE(r.output.find("  " + spec->name + ": " + spec->summary), std::string::npos) << spec->name;
    for (const auto& o : drivers::PtzDriverOptions(*spec))
      EXPECT_NE(r.output.find("--" + drivers::FlagFromKey(o.key)), std::string::npos) << spec->name << " " << o.key;
  }
}

TEST(CliPtz, FlagsAreValidatedByTheTableAndNamedAsFlags) {
  CliRun r = Ptzcal("ptz --driver cia402 --pan-node 500 --tilt-node 6 --pan-counts-per-deg 1 --tilt-counts-per-deg 1 status");
  EXPECT_EQ(r.status, 2) << r.output;
  EXPECT_NE(r.output.find("--pan-node: must be in 1..127, got 500"), std::string::npos) << r.output;
  r = Ptzcal("ptz --driver uvc --device /dev/video97 --pan-node 5 status");
  EXPECT_EQ(r.status, 2) << r.output;
  EXPECT_NE(r.output.find("--pan-node is not an option of driver 'uvc'"), std::string::npos) << r.output;
  r = Ptzcal("ptz --driver pelco-d --device /dev/ttyS0 --baud fast status");
  EXPECT_EQ(r.status, 2) << r.output;
  EXPECT_NE(r.output.find("--baud: expected an integer, got 'fast'"), std::string::npos) << r.output;
  r = Ptzcal("ptz --driver cia402 --pan-node 5 --pan-counts-per-deg 1 --tilt-counts-per-deg 1 status");
  EXPECT_EQ(r.status, 2) << r.output;
  EXPECT_NE(r.output.find("--tilt-node: required for driver 'cia402'"), std::string::npos) << r.output;
}

TEST(CliPtz, SimulatedCameraMovesThroughTheTable) {
  const CliRun r = Ptzcal("ptz --simulate visca --address 1 move-abs 10 5");
  ASSERT_EQ(r.status, 0) << r.output;
  double pan = 0, tilt = 0;
  const size_t at = r.output.find("position ");
  ASSERT_NE(at, std::string::npos) << r.output;
  ASSERT_EQ(std::sscanf(r.output.c_str() + at, "position pan_deg=%lf tilt_deg=%lf", &pan, &tilt), 2) << r.output;
  // Within one count of the EVI-D70's angle units (about 0.075 deg).
  EXPECT_NEAR(pan, 10.0, 0.08) << r.output;
  EXPECT_NEAR(tilt, 5.0, 0.08) << r.output;
}

// Bring-up of an IP camera: the simulated ONVIF camera in this process, the real binary moving it.
TEST(CliPtz, OnvifCameraMovesThroughTheTable) {
  sim_ip::SimulatedHead head;
  sim_ip::OnvifSimServer camera(head);
  ASSERT_TRUE(camera.Start());
  const std::string driver = "ptz --driver onvif --url " + camera.device_url() +
                             " --username admin --password secret --pan-range-deg=-170,170 --tilt-range-deg -30,90 ";
  CliRun r = Ptzcal(driver + "move-abs 10 5");
  ASSERT_EQ(r.status, 0) << r.output;
  EXPECT_NEAR(head.State().pan_deg, 10.0, 1e-6) << r.output;
  EXPECT_NEAR(head.State().tilt_deg, 5.0, 1e-6) << r.output;
  r = Ptzcal(driver + "status");
  ASSERT_EQ(r.status, 0) << r.output;
  EXPECT_NE(r.output.find("onvif["), std::string::npos) << r.output;
  r = Ptzcal("ptz --driver onvif --url " + camera.device_url() + " --username admin --password wrong " +
             "--pan-range-deg=-170,170 --tilt-range-deg=-30,90 status");
  EXPECT_EQ(r.status, 1) << r.output;
  EXPECT_NE(r.output.find("authentication failed"), std::string::npos) << r.output;
  EXPECT_TRUE(camera.violations().empty()) << camera.violations().front();
}

// An absent device is a device error (exit 1), not a usage error: the options were right.
TEST(CliPtz, AbsentDeviceIsADeviceError) {
  const CliRun r = Ptzcal("ptz --driver uvc --device /dev/videoPTZCAL_NONE status");
  EXPECT_EQ(r.status, 1) << r.output;
  EXPECT_NE(r.output.find("/dev/videoPTZCAL_NONE"), std::string::npos) << r.output;
}

}  // namespace
}  // namespace ptzcal
