// ptzcald on fakes: the real daemon (daemon/ptzcald/main.cpp, the same configuration parsing,
// driver table, drivers and server) with two devices' system calls replaced by the fakes of
// tests/support, so the CAN and V4L2 drivers can be started through a configuration file on a
// machine without either:
//  - SocketCAN interface "can0" (FakeCanIo) with two CiA 402 drives, nodes 5 and 6
//    (Cia402DriveSim); any other interface is absent (ENODEV), as a missing can7 is;
//  - /dev/video0 (FakeV4l2Io): a UVC camera with absolute pan (+-170 deg), tilt (-30..90 deg) and
//    zoom (100..500) controls, streaming a test pattern; any other node is absent.
// The serial drivers run on the real termios path (pty simulators started by the test).
#include <linux/videodev2.h>
#include <pthread.h>
#include <signal.h>

#include "daemon/ptzcald/hardware.h"
#include "tests/support/can/cia402_drive_sim.h"
#include "tests/support/can/fake_can_io.h"
#include "tests/support/v4l2/fake_v4l2_io.h"

int PtzcaldMain(int argc, char** argv, const ptzcal::daemon::HardwareContext& context);

int main(int argc, char** argv) {
  // The daemon reads these from a signalfd: block them before the fakes start their threads.
  sigset_t mask;
  sigemptyset(&mask);
  sigaddset(&mask, SIGTERM);
  sigaddset(&mask, SIGINT);
  sigaddset(&mask, SIGHUP);
  pthread_sigmask(SIG_BLOCK, &mask, nullptr);

  ptzcal::testing::FakeCanIo can("can0");
  ptzcal::testing::SimNodeOptions pan, tilt;
  pan.node = 5;
  tilt.node = 6;
  ptzcal::testing::Cia402DriveSim drives(can.BusFd(), {pan, tilt});
  drives.Start();

  ptzcal::testing::FakeV4l2Options video_options;
  video_options.path = "/dev/video0";
  video_options.controls = {{V4L2_CID_PAN_ABSOLUTE, -170 * 3600, 170 * 3600, 3600, 0, 0},
                            {V4L2_CID_TILT_ABSOLUTE, -30 * 3600, 90 * 3600, 3600, 0, 0},
                            {V4L2_CID_ZOOM_ABSOLUTE, 100, 500, 1, 100, 0}};
  ptzcal::testing::FakeV4l2Io video(video_options);

  ptzcal::daemon::HardwareContext context;
  context.can_io = &can;
  context.v4l2_io = &video;
  const int rc = PtzcaldMain(argc, argv, context);
  drives.Stop();
  return rc;
}
