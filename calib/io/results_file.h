// The result file written by `ptzcal selfcal` (docs/output-formats.md: the closed-form schema plus the refinement's
// "schema_version", "stddev" and "termination"; docs/output-formats.md is the field-by-field
// specification). Also the shape of the hidden truth written by `ptzcal synth`. Every angle is in
// the calib/core/rotation.h convention. No paper section: this is the report of the Kim-Hong /
// Hartley solvers.
#pragma once

#include <array>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "calib/core/camera_model.h"
#include "calib/core/distortion.h"
#include "calib/core/error.h"
#include "calib/core/rotation.h"
#include "calib/io/export.h"

namespace ptzcal::calib::io {

inline constexpr int kResultsSchemaVersion = 1;

// The names allowed in "unobservable", in this order when written.
inline constexpr std::string_view kUnobservableNames[] = {
    "focal", "fx", "fy", "skew", "principal_point", "distortion", "rotation"};
bool IsUnobservableName(std::string_view name);

struct FrameResult {
  std::string id;
  Intrinsics intrinsics;
  PanTiltRoll angles;
  // f_k / f_reference (fx), always written: with "focal" unobservable it is the only focal
  // information left (Kim-Hong Section 2.2).
  double focal_ratio = 1.0;
  std::optional<IntrinsicsStddev> stddev;
  // This frame's distortion, when a method estimated one per zoom setting; frames without one use
  // ProblemResult::distortion.
  std::optional<Distortion> distortion;
};

// An input frame that is not in `frames`, and why.
struct LeftOutFrame {
  std::string id;
  std::string reason;
};

// What the bundle found of a camera centre off the rotation centre (docs/bundle.md, "Parallax").
struct ParallaxReport {
  bool estimated = false;  // modelled in the final solve
  // The score test on the first solve (strength 1 and anisotropy about 1 without parallax).
  double test_strength = 0.0;
  double test_anisotropy = 0.0;
  // When estimated: the offset's unit direction in camera axes, its sd, and offset / distance
  // over the tracks (the offset in metres is that times a known distance).
  std::optional<std::array<double, 3>> direction;
  std::optional<double> direction_sd_deg;
  double max_offset_over_distance = 0.0;
  double median_offset_over_distance = 0.0;
};

struct ProblemResult {
  std::string id;
  bool ok = false;
  // With ok: false when the solver stopped without reporting convergence (status
  // "not-converged"; the numbers are where it stopped, `termination` says why).
  bool converged = true;
  std::string error;   // status "error" only
  std::string method;  // the method that produced the numbers (auto resolves to one)
  double rms_px = 0.0;
  std::vector<FrameResult> frames;
  std::vector<std::string> unobservable;
  std::optional<Distortion> distortion;    // written when a method estimated one for all frames
  std::optional<std::string> termination;  // the solver's reason, nonlinear methods only
  std::vector<std::string> warnings;       // e.g. angle priors outvoted by the images
  std::vector<LeftOutFrame> left_out;      // input frames not in `frames`
  // Parameters whose estimate is mostly the prior's (e.g. "principal_point": the data cannot pin
  // it, the weak prior around the image centre holds it).
  std::vector<std::string> prior_dominated;
  // Bundle methods that tested for parallax (written as "parallax").
  std::optional<ParallaxReport> parallax;

  // "ok", "not-converged" or "error".
  std::string_view Status() const { return !ok ? "error" : converged ? "ok" : "not-converged"; }
};

struct ResultsFile {
  int schema_version = kResultsSchemaVersion;
  std::vector<ProblemResult> results;
};

// JSON text. Parameters listed as unobservable are written as null (fx and fy for "focal";
// cx and cy for "principal_point"; pan/tilt/roll for "rotation"; the coefficients for
// "distortion"), never as a number that looks like a calibration.
std::string ResultsToJson(const ResultsFile& file);

// Reads a results (or truth) file back; Errc::kParse naming the field on malformed input.
// Nulls come back as 0 with the name listed in `unobservable`.
Result<ResultsFile> ParseResults(std::string_view json_text);

}  // namespace ptzcal::calib::io
