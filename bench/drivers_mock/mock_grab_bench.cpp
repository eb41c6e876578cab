// The mock camera's CPU per grab, measured through the driver (SyntheticFrameSource, which loads
// ptzcal_mock_camera.so at the first grab and renders with calib/vision/frame_renderer.h): the
// first grab (module load, scene, the first view's sky tiles), a new view (the poses of a
// recalibration: a 3 x 3 grid per zoom, each view mostly unseen), the same view again (sensor
// noise only), at the wide and the tele end of the default lens, and the resident memory after.
// CPU is this thread's (the renderer runs on the grabbing thread); wall includes frame pacing.
// Run: build/default/bench/drivers_mock/mock_grab_bench
#include <time.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <string>
#include <vector>

#include "drivers/mock/synthetic_frame_source.h"

namespace {

using ptzcal::drivers::MockPose;
using ptzcal::drivers::SyntheticCamera;
using ptzcal::drivers::SyntheticFrameSource;

double ThreadCpuMs() {
  timespec t{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
  return 1e3 * static_cast<double>(t.tv_sec) + 1e-6 * static_cast<double>(t.tv_nsec);
}

double WallMs() {
  timespec t{};
  clock_gettime(CLOCK_MONOTONIC, &t);
  return 1e3 * static_cast<double>(t.tv_sec) + 1e-6 * static_cast<double>(t.tv_nsec);
}

long StatusKb(const char* key) {
  std::ifstream in("/proc/self/status");
  std::string line;
  const std::string prefix = std::string(key) + ":";
  while (std::getline(in, line))
    if (line.rfind(prefix, 0) == 0) return std::stol(line.substr(prefix.size()));
  return -1;
}

}  // namespace

int main() {
  SyntheticCamera camera;  // the defaults: 640x480, 700 to 2100 px, supersample 2
  MockPose pose;
  SyntheticFrameSource source(camera, [&pose] { return pose; });
  if (!source.Open() || !source.Start()) {
    std::fprintf(stderr, "mock camera did not open\n");
    return 1;
  }
  const long rss_before_kb = StatusKb("VmRSS");
  auto grab = [&](const char* what) -> double {
    const double c0 = ThreadCpuMs();
    auto f = source.Grab(5000);
    const double cpu = ThreadCpuMs() - c0;
    if (!f) {
      std::fprintf(stderr, "%s: %s\n", what, f.error().ToString().c_str());
      std::exit(1);
    }
    return cpu;
  };

  std::printf("mock camera grabs (640x480, supersample 2, default lens), CPU ms on the grabbing thread\n");
  const double w0 = WallMs();
  const double first = grab("first grab");
  std::printf("%-34s %8.1f  (wall %.1f ms: module load, scene, first view)\n", "first grab", first, WallMs() - w0);
  for (const double zoom : {0.0, 1.0}) {
    const double field_deg = zoom == 0.0 ? 40.0 : 14.0;  // pose spacing: most of each view unseen
    std::vector<double> new_view, same_view;
    for (int i = 0; i < 9; ++i) {
      pose = {30.0 + field_deg * (i % 3 - 1), field_deg * 0.7 * (i / 3 - 1), zoom};
      new_view.push_back(grab("new view"));
      same_view.push_back(grab("same view"));
    }
    double sum_new = 0, sum_same = 0, max_new = 0;
    for (size_t i = 0; i < new_view.size(); ++i) {
      sum_new += new_view[i];
      sum_same += same_view[i];
      max_new = std::max(max_new, new_view[i]);
    }
    const double f = camera.FocalAt(zoom);
    std::printf("new view, zoom %.0f (f %4.0f px), 9 poses  %8.1f  mean, %.1f max\n", zoom, f, sum_new / 9, max_new);
    std::printf("same view again, zoom %.0f              %8.1f  mean\n", zoom, sum_same / 9);
  }
  std::printf("resident memory: %ld kB before the first grab, %ld kB after, peak %ld kB\n", rss_before_kb,
              StatusKb("VmRSS"), StatusKb("VmHWM"));
  return 0;
}
