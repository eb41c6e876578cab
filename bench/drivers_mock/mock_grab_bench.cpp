// The mock camera's CPU per grab, measured through the driver (SyntheticFrameSource, which loads
// ptzcal_mock_camera.so at the first grab and renders with calib/vision/frame_renderer.h): the
// first grab (module load, scene, the first view's sky tiles), a new view (the poses of a
// recalibration: a 3 x 3 grid per zoom, each view mostly unseen), the same view again (sensor
// noise only), at the wide and the tele end of the default lens, and the resident memory after.
// CPU is the process's, all threads (the renderer splits a frame into bands of rows, one per
// core); wall includes the frame pacing (the mock's frame interval after the previous grab).
// Run: build/default/bench/drivers_mock/mock_grab_bench
#include <time.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <string>
#include <thread>
#include <vector>

#include "drivers/mock/synthetic_frame_source.h"

namespace {

using ptzcal::drivers::MockPose;
using ptzcal::drivers::SyntheticCamera;
using ptzcal::drivers::SyntheticFrameSource;

// The process's CPU (the renderer's bands run on threads of their own; nothing else runs here).
double CpuMs() {
  timespec t{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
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
  struct Cost {
    double cpu_ms, wall_ms;
  };
  auto grab = [&](const char* what) -> Cost {
    const double c0 = CpuMs(), w = WallMs();
    auto f = source.Grab(5000);
    const Cost cost{CpuMs() - c0, WallMs() - w};
    if (!f) {
      std::fprintf(stderr, "%s: %s\n", what, f.error().ToString().c_str());
      std::exit(1);
    }
    return cost;
  };

  std::printf("mock camera grabs (640x480, supersample 2, default lens, %u cores), CPU ms (all threads) and wall ms\n",
              std::thread::hardware_concurrency());
  const Cost first = grab("first grab");
  std::printf("%-40s cpu %6.1f  wall %6.1f  (module load, scene, first view)\n", "first grab", first.cpu_ms, first.wall_ms);
  for (const double zoom : {0.0, 1.0}) {
    const double field_deg = zoom == 0.0 ? 40.0 : 14.0;  // pose spacing: most of each view unseen
    std::vector<Cost> new_view, same_view;
    for (int i = 0; i < 9; ++i) {
      pose = {30.0 + field_deg * (i % 3 - 1), field_deg * 0.7 * (i / 3 - 1), zoom};
      new_view.push_back(grab("new view"));
      same_view.push_back(grab("same view"));
    }
    double cpu_new = 0, wall_new = 0, cpu_same = 0, wall_same = 0, max_new = 0;
    for (size_t i = 0; i < new_view.size(); ++i) {
      cpu_new += new_view[i].cpu_ms;
      wall_new += new_view[i].wall_ms;
      cpu_same += same_view[i].cpu_ms;
      wall_same += same_view[i].wall_ms;
      max_new = std::max(max_new, new_view[i].cpu_ms);
    }
    const double f = camera.FocalAt(zoom);
    std::printf("new view, zoom %.0f (f %4.0f px), mean of 9   cpu %6.1f  wall %6.1f  (cpu max %.1f)\n", zoom, f,
                cpu_new / 9, wall_new / 9, max_new);
    std::printf("same view again, zoom %.0f, mean of 9        cpu %6.1f  wall %6.1f\n", zoom, cpu_same / 9, wall_same / 9);
  }
  std::printf("resident memory: %ld kB before the first grab, %ld kB after, peak %ld kB\n", rss_before_kb,
              StatusKb("VmRSS"), StatusKb("VmHWM"));
  return 0;
}
