// Synthetic matches problems with a known answer, for `ptzcal synth` (the README demo) and the
// pipeline tests: a camera rotating about its centre (calib/synthetic/synthetic_scene.h, the setting
// of Hartley Section 3 and Kim-Hong Section 2) seen in several frames, each paired with the
// reference frame, and the truth in the shape of a result (calib/io/results_file.h).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "calib/core/camera_model.h"
#include "calib/core/error.h"
#include "calib/core/rotation.h"
#include "calib/io/matches_file.h"
#include "calib/io/results_file.h"

namespace ptzcal::calib::selfcal {

enum class Composition {
  kPhysical,  // ref_from_cam = R_y(pan) R_x(tilt): a real pan-tilt head (rotation.h)
  kKimHong,   // ref_from_cam = R_x(tilt) R_y(pan): Kim-Hong eq 11's model (their closed form is exact)
};

struct SyntheticProblemOptions {
  std::string id = "synthetic";
  ImageSize image_size{640, 480};
  int num_frames = 3;            // >= 2; frame 0 is the reference at pan = tilt = 0
  double focal_px = 1000.0;      // of the reference frame
  double zoom_step = 0.1;        // frame k has focal_px * (1 + zoom_step * k); 0: constant zoom
  double max_angle_deg = 5.0;    // pan and tilt of frames 1.. drawn uniformly in +-[max/4, max]
  std::vector<PanTiltRoll> angles;  // if not empty, the angles of frames 1.. (size num_frames - 1)
  Composition composition = Composition::kPhysical;
  Eigen::Vector2d principal_offset_px = Eigen::Vector2d::Zero();  // from the image centre
  double skew = 0.0;
  double aspect = 1.0;           // fy / fx
  int points_per_view = 100;
  double noise_px = 0.5;         // Gaussian sigma on every coordinate
  bool write_angles = true;      // pan_deg / tilt_deg (the true ones) on the frames
  uint64_t seed = 1;
};

struct SyntheticProblem {
  io::MatchProblem problem;
  io::ProblemResult truth;  // method "truth"; rms_px is the truth's transfer RMS on the noisy matches
};

// Errors: kInvalidArgument for options out of range (fewer than 2 frames, f <= 0, ...), or
// kTooFewPoints when a frame shares fewer than 8 points with the reference (angles too large).
Result<SyntheticProblem> MakeSyntheticProblem(const SyntheticProblemOptions& options);

}  // namespace ptzcal::calib::selfcal
