// ptzcald with the fake V4L2 device (tests/support/v4l2) behind /dev/video0 and nothing else
// replaced: the real-driver configuration of the footprint bench, on a machine without a camera.
// (tests/integration/daemon/ptzcald_fakes also simulates a CAN bus, whose drive simulator thread
// would be counted as the daemon's idle CPU.)
#include "daemon/ptzcald/hardware.h"
#include "tests/support/v4l2/fake_v4l2_io.h"

int PtzcaldMain(int argc, char** argv, const ptzcal::daemon::HardwareContext& context);

int main(int argc, char** argv) {
  // The fake starts no thread, so PtzcaldMain still blocks the signals before any thread exists.
  ptzcal::testing::FakeV4l2Options video_options;
  video_options.path = "/dev/video0";
  ptzcal::testing::FakeV4l2Io video(video_options);
  ptzcal::daemon::HardwareContext context;
  context.v4l2_io = &video;
  return PtzcaldMain(argc, argv, context);
}
