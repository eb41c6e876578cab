// The synthetic experiments of Hartley, "Self-calibration of stationary cameras", Section 10.1
// (Tables 1-5: N views whose principal rays lie within theta of +z, 100 points uniform on the
// unit sphere each visible in at least two views, a 700 x 460 image with k_u = k_v = 1000 and
// the principal point at the centre) and Section 13.1 (Table 8: two views 50% overlapping side
// by side, a rotation of 19.29 deg about y, principal point (20, 30) from the centre, 100
// matches, square pixels). Shared by the unit tests and the accuracy harness so that both run
// the same protocol. Pixel coordinates follow calib/core/camera_model.h (origin top-left), so
// Hartley's centred principal point (0, 0) is (350, 230) here.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <vector>

#include "calib/core/camera_model.h"
#include "calib/core/error.h"
#include "calib/geometry/chaining.h"
#include "calib/geometry/hartley_rotating.h"
#include "calib/geometry/two_view.h"
#include "calib/synthetic/synthetic_scene.h"

namespace ptzcal::calib::hartley_experiment {

inline constexpr ImageSize kImageSize{700, 460};

struct MultiViewSetup {
  int num_views = 3;
  double cone_deg = 10.0;  // principal rays within this angle of +z
  // Roll about the principal ray: uniform in [-max_roll_deg, max_roll_deg]. Hartley says
  // "arbitrary orientations"; 180 reads that as any roll (docs/geometry.md discusses both).
  double max_roll_deg = 180.0;
  int num_points = 100;
  Intrinsics intrinsics{1000.0, 1000.0, 0.0, 350.0, 230.0};
};

// Views and rays of one configuration, with clean observations and a unit-variance noise
// direction per observation: the pixel at noise sigma is clean + sigma * unit (Table 1's "the
// displacements of each pixel due to noise are in the same direction for all noise levels").
struct Configuration {
  std::vector<SyntheticView> views;
  std::vector<Eigen::Vector3d> rays;
  // [view] -> (point index, clean pixel, unit noise)
  struct Obs {
    int point;
    Eigen::Vector2d clean, unit_noise;
  };
  std::vector<std::vector<Obs>> observations;

  // Matches between every pair of views at noise sigma.
  std::vector<ImagePairMatches> Matches(double sigma) const;
};

Configuration MakeMultiView(const MultiViewSetup& setup, uint64_t seed);

// Table 8: two views, 50% overlap side by side, 100 matches in the overlap.
struct TwoViewSetup {
  double pan_deg = 19.29;  // half the image width at k_u = 1000: atan(350 / 1000)
  int num_points = 100;
  Intrinsics intrinsics{1000.0, 1000.0, 0.0, 370.0, 260.0};
};
Configuration MakeTwoView(const TwoViewSetup& setup, uint64_t seed);

// Section 5.2 chaining from view 0 (the reference) then Section 6.
Result<RotatingCalibration> RunRotatingLinear(const Configuration& config, double sigma);

// A DLT homography and its covariance (residual-scaled) for every pair of views sharing at
// least 8 matches, then the weighted Section 6 (CalibrateRotatingWeighted) over all of them.
Result<RotatingCalibration> RunRotatingWeighted(const Configuration& config, double sigma);

enum class LinearMethod {
  kSection6,  // RunRotatingLinear: Hartley's equations as printed, homographies from view 0
  kWeighted,  // RunRotatingWeighted
};

// Table 3: `runs` configurations (seeds first_seed, first_seed + 1, ...) of the 3-view, 10 deg
// protocol at one noise level. Statistics are over the runs that succeed with the focal length
// observable; runs flagged near-exceptional (unobservable non-empty, Section 12) and failed runs
// are counted, not averaged. Principal point relative to the image centre, as in the paper.
struct Table3Statistics {
  int ok = 0, flagged = 0, failed = 0;
  // k_u, k_v, p_u, p_v, skew
  double mean[5] = {0, 0, 0, 0, 0};
  double sigma[5] = {0, 0, 0, 0, 0};
  double ku_median = 0.0;
  double ku_robust_sigma = 0.0;  // half the 16-84 percentile range of k_u
  int ku_far = 0;                // unflagged runs with |k_u - 1000| > 150 (15%)
};
Table3Statistics RunTable3(double sigma, uint64_t first_seed, int runs, LinearMethod method);

// Section 5.1 DLT between views 0 and 1 then Section 11.
Result<TwoViewCalibration> RunTwoView(const Configuration& config, double sigma,
                                      TwoViewConstraint constraint);

}  // namespace ptzcal::calib::hartley_experiment
