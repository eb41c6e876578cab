// The image pipeline on real hand-held rotation sets: every subdirectory of the directory given
// (or the directory itself when it holds the images) is one set, its images in name order, the
// first the reference. Each set runs in a fresh child process, so that its peak RSS is its own.
// Prints per set: status, focal length, principal point (and its offset from the centre), k1,
// reprojection RMS, frames placed and left out, prior-dominated parameters, wall time, peak RSS.
// Images of one set whose sizes differ by a few pixels (cropped exports) are cropped to the
// common size about their centres, and the line says so. No reference values: the sets have no
// published calibration.
//
//   calib_imagecal_real_sets DIR [--runs N] [--max-detection-pixels P] [--fine-descriptors]
// --runs N repeats each set; the other two set vision::FeatureOptions (to compare with detection
// at full resolution and descriptors at the keypoint's own octave).
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "calib/imagecal/image_selfcal.h"

extern char** environ;

namespace {

namespace fs = std::filesystem;
using namespace ptzcal::calib;

long StatusKb(const char* field) {
  std::ifstream in("/proc/self/status");
  std::string line;
  const size_t n = std::strlen(field);
  while (std::getline(in, line))
    if (line.compare(0, n, field) == 0 && line.size() > n && line[n] == ':') return std::atol(line.c_str() + n + 1);
  return -1;
}

bool IsImage(const fs::path& p) {
  std::string e = p.extension().string();
  std::transform(e.begin(), e.end(), e.begin(), [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return e == ".jpg" || e == ".jpeg" || e == ".png" || e == ".tif" || e == ".tiff" || e == ".bmp";
}

std::vector<fs::path> ImagesIn(const fs::path& dir) {
  std::vector<fs::path> out;
  for (const auto& e : fs::directory_iterator(dir))
    if (e.is_regular_file() && IsImage(e.path())) out.push_back(e.path());
  std::sort(out.begin(), out.end());
  return out;
}

// Child: one set, one line of results on stdout (tab-separated fields, see Print).
int RunSet(const fs::path& dir, double max_detection_pixels, bool fine_descriptors) {
  const auto paths = ImagesIn(dir);
  std::vector<ImageFrame> frames;
  int min_w = 1 << 30, min_h = 1 << 30, max_w = 0, max_h = 0;
  std::vector<cv::Mat> images;
  for (const fs::path& p : paths) {
    cv::Mat g = cv::imread(p.string(), cv::IMREAD_GRAYSCALE);
    if (g.empty()) {
      std::printf("error\tcannot read %s\n", p.filename().c_str());
      return 0;
    }
    min_w = std::min(min_w, g.cols), min_h = std::min(min_h, g.rows);
    max_w = std::max(max_w, g.cols), max_h = std::max(max_h, g.rows);
    images.push_back(g);
  }
  std::string note;
  if (max_w != min_w || max_h != min_h)
    note = "cropped to " + std::to_string(min_w) + "x" + std::to_string(min_h) + " (sizes up to " + std::to_string(max_w) +
           "x" + std::to_string(max_h) + ")";
  for (size_t i = 0; i < images.size(); ++i) {
    ImageFrame f;
    f.id = paths[i].filename().string();
    const int x0 = (images[i].cols - min_w) / 2, y0 = (images[i].rows - min_h) / 2;
    f.grey = images[i](cv::Rect(x0, y0, min_w, min_h)).clone();
    frames.push_back(std::move(f));
  }
  images.clear();
  const auto t0 = std::chrono::steady_clock::now();
  ImageSelfCalOptions options;
  if (max_detection_pixels >= 0.0) options.features.max_detection_pixels = max_detection_pixels;
  if (fine_descriptors) options.features.sift_descriptors_one_octave_up = false;
  auto r = SelfCalibrateFromImages(frames, options);
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  const long peak_kb = StatusKb("VmHWM");
  std::string status, focal = "-", pp = "-", pp_off = "-", k1 = "-", rms = "-", left = "", placed = "-", prior = "", why = "";
  char buf[128];
  if (!r) {
    status = "error";
    why = r.error().message;
  } else {
    const io::ProblemResult& p = r->result;
    status = std::string(p.Status());
    if (!p.ok) why = p.error;
    if (p.termination && !p.converged) why = *p.termination;
    if (p.ok && !p.frames.empty()) {
      const Intrinsics& k = p.frames[0].intrinsics;
      auto unobservable = [&](const char* name) {
        return std::find(p.unobservable.begin(), p.unobservable.end(), name) != p.unobservable.end();
      };
      // Where the solver stopped, but said as what it is: an unobservable value is no estimate.
      std::snprintf(buf, sizeof buf, unobservable("focal") ? "unobservable (%.1f)" : "%.1f", k.fx), focal = buf;
      std::snprintf(buf, sizeof buf, unobservable("principal_point") ? "unobservable (%.1f, %.1f)" : "(%.1f, %.1f)", k.cx, k.cy), pp = buf;
      std::snprintf(buf, sizeof buf, "(%+.1f, %+.1f)", k.cx - 0.5 * min_w, k.cy - 0.5 * min_h), pp_off = buf;
      const Distortion* d = p.distortion ? &*p.distortion : p.frames[0].distortion ? &*p.frames[0].distortion : nullptr;
      if (unobservable("distortion")) k1 = "unobservable";
      else if (d && !d->coeffs.empty()) std::snprintf(buf, sizeof buf, "%+.4f", d->coeffs[0]), k1 = buf;
      std::snprintf(buf, sizeof buf, "%.3f", p.rms_px), rms = buf;
    }
    placed = std::to_string(p.frames.size()) + "/" + std::to_string(frames.size());
    for (const io::LeftOutFrame& l : p.left_out) left += (left.empty() ? "" : ",") + l.id;
    for (const std::string& s : p.prior_dominated) prior += (prior.empty() ? "" : ",") + s;
  }
  std::printf("%s\t%s\t%s\t%s\t%s\t%s\t%s\t%s\t%s\t%.2f\t%.1f\t%s\t%s\n", status.c_str(), focal.c_str(), pp.c_str(),
              pp_off.c_str(), k1.c_str(), rms.c_str(), placed.c_str(), left.empty() ? "-" : left.c_str(),
              prior.empty() ? "-" : prior.c_str(), wall, peak_kb / 1024.0, note.c_str(), why.c_str());
  return 0;
}

std::string Spawn(const fs::path& set, const std::vector<std::string>& options) {
  int fd[2];
  if (pipe(fd) != 0) return "";
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_adddup2(&actions, fd[1], STDOUT_FILENO);
  posix_spawn_file_actions_addclose(&actions, fd[0]);
  std::vector<std::string> args = {"calib_imagecal_real_sets", "--one", set.string()};
  args.insert(args.end(), options.begin(), options.end());
  std::vector<char*> argv;
  for (auto& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  pid_t pid = -1;
  const int rc = posix_spawn(&pid, "/proc/self/exe", &actions, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&actions);
  close(fd[1]);
  std::string text;
  if (rc == 0) {
    char buf[1024];
    for (ssize_t k; (k = read(fd[0], buf, sizeof buf)) > 0;) text.append(buf, static_cast<size_t>(k));
    int status = 0;
    waitpid(pid, &status, 0);
    if (!WIFEXITED(status) || WEXITSTATUS(status) != 0) text = "crashed\n";
  }
  close(fd[0]);
  if (!text.empty() && text.back() == '\n') text.pop_back();
  return text;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) {
    std::fprintf(stderr, "usage: %s DIR [--runs N] [--max-detection-pixels P] [--fine-descriptors]\n", argv[0]);
    return 2;
  }
  int runs = 1;
  double max_detection_pixels = -1.0;
  bool fine_descriptors = false;
  std::vector<std::string> child_options;
  const bool child = std::strcmp(argv[1], "--one") == 0;
  for (int i = child ? 3 : 2; i < argc; ++i) {
    if (std::strcmp(argv[i], "--runs") == 0 && i + 1 < argc) {
      runs = std::max(1, std::atoi(argv[++i]));
    } else if (std::strcmp(argv[i], "--max-detection-pixels") == 0 && i + 1 < argc) {
      max_detection_pixels = std::atof(argv[++i]);
      child_options.insert(child_options.end(), {"--max-detection-pixels", argv[i]});
    } else if (std::strcmp(argv[i], "--fine-descriptors") == 0) {
      fine_descriptors = true;
      child_options.push_back(argv[i]);
    } else {
      std::fprintf(stderr, "unknown option %s\n", argv[i]);
      return 2;
    }
  }
  if (child) return argc >= 3 ? RunSet(argv[2], max_detection_pixels, fine_descriptors) : 2;
  const fs::path root = argv[1];
  std::error_code ec;
  if (!fs::is_directory(root, ec)) {
    std::fprintf(stderr, "%s: not a directory\n", root.c_str());
    return 2;
  }
  std::vector<fs::path> sets;
  if (!ImagesIn(root).empty()) sets.push_back(root);
  for (const auto& e : fs::directory_iterator(root))
    if (e.is_directory() && ImagesIn(e.path()).size() >= 2) sets.push_back(e.path());
  std::sort(sets.begin(), sets.end());
  if (sets.empty()) {
    std::fprintf(stderr, "%s: no set of two or more images\n", root.c_str());
    return 2;
  }
  std::printf("set\timages\tstatus\tfocal px\tprincipal point\tpp - centre\tk1\tRMS px\tplaced\tleft out\tprior-dominated\twall s\tpeak RSS MB\tnote\twhy\n");
  for (const fs::path& s : sets)
    for (int k = 0; k < runs; ++k)
      std::printf("%s\t%zu\t%s\n", s.filename().c_str(), ImagesIn(s).size(), Spawn(s, child_options).c_str());
  return 0;
}
