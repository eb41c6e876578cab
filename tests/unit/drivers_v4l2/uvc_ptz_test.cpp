// UvcPtz against FakeV4l2Io's controls: ranges from QUERYCTRL, degrees <-> arc-seconds with the
// step rounding, zoom normalisation, relative and speed controls, refusals that send nothing.
#include "drivers/uvc/uvc_ptz.h"

#include <gtest/gtest.h>
#include <linux/videodev2.h>

#include <cmath>

#include "tests/support/v4l2/fake_v4l2_io.h"

namespace ptzcal::drivers {
namespace {

using testing::FakeV4l2Control;
using testing::FakeV4l2Io;
using testing::FakeV4l2Options;

// A camera with absolute controls: pan +-170 deg and tilt -30..+90 deg in 1 deg steps (3600
// arc-seconds), zoom raw 100..500.
FakeV4l2Options AbsoluteCamera() {
  FakeV4l2Options o;
  o.controls = {{V4L2_CID_PAN_ABSOLUTE, -170 * 3600, 170 * 3600, 3600, 0, 0},
                {V4L2_CID_TILT_ABSOLUTE, -30 * 3600, 90 * 3600, 3600, 0, 0},
                {V4L2_CID_ZOOM_ABSOLUTE, 100, 500, 1, 100, 0}};
  return o;
}

FakeV4l2Options RelativeCamera() {
  FakeV4l2Options o;
  o.controls = {{V4L2_CID_PAN_RELATIVE, -36000, 36000, 1, 0, V4L2_CTRL_FLAG_WRITE_ONLY},
                {V4L2_CID_TILT_RELATIVE, -36000, 36000, 1, 0, V4L2_CTRL_FLAG_WRITE_ONLY},
                {V4L2_CID_PAN_SPEED, -10, 10, 1, 0, 0},
                {V4L2_CID_TILT_SPEED, -8, 8, 1, 0, 0}};
  return o;
}

TEST(DriversV4l2UvcPtzTest, RangesComeFromQueryctrl) {
  FakeV4l2Io fake(AbsoluteCamera());
  UvcPtz ptz(UvcPtzOptions{}, &fake);
  ASSERT_TRUE(ptz.Open());
  const auto caps = ptz.Capabilities();
  EXPECT_TRUE(caps.has_pan);
  EXPECT_TRUE(caps.has_tilt);
  EXPECT_TRUE(caps.has_zoom);
  EXPECT_TRUE(caps.absolute_move);
  EXPECT_TRUE(caps.reports_position);
  EXPECT_FALSE(caps.continuous_move);
  EXPECT_DOUBLE_EQ(caps.pan_deg.min, -170.0);
  EXPECT_DOUBLE_EQ(caps.pan_deg.max, 170.0);
  EXPECT_DOUBLE_EQ(caps.tilt_deg.min, -30.0);
  EXPECT_DOUBLE_EQ(caps.tilt_deg.max, 90.0);
  EXPECT_DOUBLE_EQ(caps.pan_step_deg, 1.0);
  EXPECT_DOUBLE_EQ(caps.zoom_raw.min, 100.0);
  EXPECT_DOUBLE_EQ(caps.zoom_raw.max, 500.0);
  EXPECT_EQ(ptz.Name(), "uvc[/dev/video0]");
}

TEST(DriversV4l2UvcPtzTest, AbsoluteMoveWritesArcSecondsRoundedToTheStep) {
  FakeV4l2Io fake(AbsoluteCamera());
  UvcPtz ptz(UvcPtzOptions{}, &fake);
  ASSERT_TRUE(ptz.Open());
  AbsoluteMove m;
  m.pan_deg = 10.4;   // 37440 arc-seconds, nearest step 36000
  m.tilt_deg = -5.0;  // -18000
  m.zoom = 0.25;      // 100 + 0.25 * 400 = 200
  ASSERT_TRUE(ptz.MoveAbsolute(m));
  EXPECT_EQ(fake.ControlValue(V4L2_CID_PAN_ABSOLUTE), 36000);
  EXPECT_EQ(fake.ControlValue(V4L2_CID_TILT_ABSOLUTE), -18000);
  EXPECT_EQ(fake.ControlValue(V4L2_CID_ZOOM_ABSOLUTE), 200);
  auto p = ptz.Position();
  ASSERT_TRUE(p);
  EXPECT_DOUBLE_EQ(p->pan_deg, 10.0);
  EXPECT_DOUBLE_EQ(p->tilt_deg, -5.0);
  EXPECT_DOUBLE_EQ(p->zoom_raw, 200.0);
  EXPECT_DOUBLE_EQ(p->zoom, 0.25);
  EXPECT_FALSE(p->moving);
  EXPECT_TRUE(ptz.WaitIdle(100));

  m = {};
  m.zoom_raw = 450;
  m.zoom = 0.0;  // raw wins
  ASSERT_TRUE(ptz.MoveAbsolute(m));
  EXPECT_EQ(fake.ControlValue(V4L2_CID_ZOOM_ABSOLUTE), 450);
  EXPECT_EQ(fake.ControlValue(V4L2_CID_PAN_ABSOLUTE), 36000);  // untouched axis
}

TEST(DriversV4l2UvcPtzTest, DirectionFlipsTheSign) {
  FakeV4l2Io fake(AbsoluteCamera());
  UvcPtzOptions o;
  o.pan_direction = -1;
  UvcPtz ptz(o, &fake);
  ASSERT_TRUE(ptz.Open());
  AbsoluteMove m;
  m.pan_deg = 20.0;
  ASSERT_TRUE(ptz.MoveAbsolute(m));
  EXPECT_EQ(fake.ControlValue(V4L2_CID_PAN_ABSOLUTE), -72000);
  EXPECT_DOUBLE_EQ(ptz.Position()->pan_deg, 20.0);
}

TEST(DriversV4l2UvcPtzTest, RefusedMovesSendNothing) {
  FakeV4l2Io fake(AbsoluteCamera());
  UvcPtz ptz(UvcPtzOptions{}, &fake);
  ASSERT_TRUE(ptz.Open());
  AbsoluteMove m;
  m.pan_deg = 10.0;
  m.tilt_deg = 95.0;  // above the device's 90
  auto r = ptz.MoveAbsolute(m);
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, Errc::kInvalidArgument);
  m.tilt_deg = std::nan("");
  r = ptz.MoveAbsolute(m);
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, Errc::kInvalidArgument);
  m = {};
  m.zoom = 1.5;
  ASSERT_FALSE(ptz.MoveAbsolute(m));
  EXPECT_TRUE(fake.ControlWrites().empty());
}

TEST(DriversV4l2UvcPtzTest, RelativeMoveOnAbsoluteControls) {
  FakeV4l2Io fake(AbsoluteCamera());
  UvcPtz ptz(UvcPtzOptions{}, &fake);
  ASSERT_TRUE(ptz.Open());
  AbsoluteMove a;
  a.pan_deg = 5.0;
  ASSERT_TRUE(ptz.MoveAbsolute(a));
  RelativeMove m;
  m.pan_deg = 3.0;
  m.tilt_deg = -2.0;
  ASSERT_TRUE(ptz.MoveRelative(m));
  EXPECT_EQ(fake.ControlValue(V4L2_CID_PAN_ABSOLUTE), 8 * 3600);
  EXPECT_EQ(fake.ControlValue(V4L2_CID_TILT_ABSOLUTE), -2 * 3600);
}

TEST(DriversV4l2UvcPtzTest, RelativeAndSpeedControlsWhereOnlyThoseExist) {
  FakeV4l2Io fake(RelativeCamera());
  UvcPtz ptz(UvcPtzOptions{}, &fake);
  ASSERT_TRUE(ptz.Open());
  const auto caps = ptz.Capabilities();
  EXPECT_FALSE(caps.absolute_move);
  EXPECT_TRUE(caps.relative_move);
  EXPECT_TRUE(caps.continuous_move);
  EXPECT_FALSE(caps.reports_position);

  RelativeMove m;
  m.pan_deg = 2.0;
  m.tilt_deg = -1.5;
  ASSERT_TRUE(ptz.MoveRelative(m));
  auto writes = fake.ControlWrites();
  ASSERT_EQ(writes.size(), 2u);
  EXPECT_EQ(writes[0], std::make_pair(uint32_t{V4L2_CID_PAN_RELATIVE}, 7200));
  EXPECT_EQ(writes[1], std::make_pair(uint32_t{V4L2_CID_TILT_RELATIVE}, -5400));

  ContinuousMove c;
  c.pan_speed = 0.5;
  c.tilt_speed = -1.0;
  ASSERT_TRUE(ptz.MoveContinuous(c));
  EXPECT_EQ(fake.ControlValue(V4L2_CID_PAN_SPEED), 5);
  EXPECT_EQ(fake.ControlValue(V4L2_CID_TILT_SPEED), -8);
  auto busy = ptz.WaitIdle(10);
  ASSERT_FALSE(busy);
  EXPECT_EQ(busy.error().code, Errc::kBusy);

  ASSERT_TRUE(ptz.Stop());
  EXPECT_EQ(fake.ControlValue(V4L2_CID_PAN_SPEED), 0);
  EXPECT_EQ(fake.ControlValue(V4L2_CID_TILT_SPEED), 0);

  AbsoluteMove a;
  a.pan_deg = 1.0;
  auto r = ptz.MoveAbsolute(a);
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, Errc::kNotSupported);
}

TEST(DriversV4l2UvcPtzTest, CameraWithoutPtzControlsIsRefused) {
  FakeV4l2Io fake;
  UvcPtz ptz(UvcPtzOptions{}, &fake);
  auto r = ptz.Open();
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, Errc::kNotSupported);
  EXPECT_FALSE(ptz.IsOpen());
  EXPECT_EQ(fake.OpenFds(), 0);
}

TEST(DriversV4l2UvcPtzTest, UnplugIsDeviceGone) {
  FakeV4l2Io fake(AbsoluteCamera());
  UvcPtz ptz(UvcPtzOptions{}, &fake);
  ASSERT_TRUE(ptz.Open());
  fake.Unplug();
  auto p = ptz.Position();
  ASSERT_FALSE(p);
  EXPECT_EQ(p.error().code, Errc::kDeviceGone);
  ptz.Close();
  EXPECT_EQ(fake.OpenFds(), 0);
  auto n = ptz.Position();
  ASSERT_FALSE(n);
  EXPECT_EQ(n.error().code, Errc::kNotOpen);
}

}  // namespace
}  // namespace ptzcal::drivers
