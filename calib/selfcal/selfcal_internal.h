// Internals of the selfcal pipeline shared by selfcal.cpp and refine.cpp (and their tests); not
// part of the API.
#pragma once

#include <Eigen/Core>
#include <vector>

#include "calib/core/error.h"
#include "calib/io/matches_file.h"
#include "calib/io/results_file.h"
#include "calib/selfcal/selfcal.h"

namespace ptzcal::calib::selfcal::internal {

inline constexpr bool kHaveBundle = true;
#ifdef PTZCAL_SELFCAL_HAVE_PANTILT_REFINE
inline constexpr bool kHavePanTiltRefine = true;
#else
inline constexpr bool kHavePanTiltRefine = false;
#endif

// `auto` keeps the earlier of two closed forms (pan-tilt-closed-form, rotating-linear,
// two-view-square-pixels, two-view-zero-skew) unless a later one has an rms_px below
// kAutoImprovement times it, less kAutoTieFloorPx: noise-free ties go to the simpler model.
inline constexpr double kAutoImprovement = 0.95;
inline constexpr double kAutoTieFloorPx = 1e-9;

// A hardware angle further than this from the image estimate gets a warning in the result.
inline constexpr double kAngleDisagreementDeg = 2.0;

struct Links {
  // x_k ~ h_from_ref[k] x_ref, pixels, det 1; [0] = identity.
  std::vector<Eigen::Matrix3d> h_from_ref;
  // Every match of frame k as a row (u_ref, v_ref, u_k, v_k): matches with the reference as
  // they are, matches with another frame m carried back by h_from_ref[m]^-1. [0] is empty.
  std::vector<std::vector<Eigen::Vector4d>> carried;
  // Frames no chain of pairs links to the reference (their h_from_ref is meaningless), and why.
  std::vector<std::pair<int, std::string>> unreachable;
};

// Hartley's chaining (calib/geometry/chaining.h) with the first frame as the reference. Frames
// it cannot reach are listed in `unreachable`, not an error.
Result<Links> LinkFrames(const io::MatchProblem& problem);

// The closed form `auto` chooses (finished: rms_px and warnings set).
io::ProblemResult BestClosedForm(const io::MatchProblem& problem, const Links& links);

// pan-tilt-refined / rotating-bundle from a finished closed-form start (refine.cpp).
// With `solution` the bundle's details are stored there too.
io::ProblemResult Refine(const io::MatchProblem& problem, const Links& links,
                         const io::ProblemResult& start, Method method, const Options& options,
                         Solution* solution = nullptr);

}  // namespace ptzcal::calib::selfcal::internal
