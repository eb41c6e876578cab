// The matches file: the input of `ptzcal selfcal` (schema: docs/matches-format.md).
// One file holds several independent self-calibration problems, each a set of frames of one
// rotating camera and point correspondences between pairs of them, in pixels with the origin at
// the top-left and the image centre at (width/2, height/2) (calib/core/camera_model.h). The
// reader validates everything a solver relies on, so a malformed file is rejected with a message
// naming the problem and the field, e.g.
//   problems[0] "p1": pairs[2].points[5][1]: expected a number, got string
// No paper section: this is the interface to Kim-Hong Section 2 / Hartley Section 3 inputs.
#pragma once

#include <Eigen/Core>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "calib/core/camera_model.h"
#include "calib/core/error.h"

namespace ptzcal::calib::io {

struct MatchFrame {
  std::string id;
  std::optional<double> pan_deg;   // hardware-reported, relative to the first frame
  std::optional<double> tilt_deg;  // (calib/core/rotation.h convention)
  // Hardware zoom reading: frames with equal values share intrinsics in the bundle; a frame
  // without one is at the reference's setting. No frame with one: the closed form decides.
  std::optional<double> zoom = std::nullopt;
};

struct MatchPair {
  std::string from;  // frame ids; a row is (u_from, v_from, u_to, v_to)
  std::string to;
  std::vector<Eigen::Vector4d> points;
};

struct MatchProblem {
  std::string id;
  ImageSize image_size;
  std::vector<MatchFrame> frames;  // frames[0] is the reference
  std::vector<MatchPair> pairs;

  // Index of the frame with this id, or -1.
  int FrameIndex(std::string_view frame_id) const;
};

struct MatchesFile {
  std::vector<MatchProblem> problems;
};

// Parses and validates the JSON text. Errc::kParse with every problem found (one per line, at
// most 20), each naming where: `problems[i] "id": field: what`. JSON syntax errors give the line
// and column. Bare NaN / Infinity tokens (which some writers emit) are reported as non-finite
// values of the field they stand in, not as syntax errors.
Result<MatchesFile> ParseMatches(std::string_view json_text);
Result<MatchesFile> ReadMatchesFile(const std::string& path);

// Serialises a problem set in the same schema (numbers with round-trip precision).
std::string MatchesToJson(const MatchesFile& file);

}  // namespace ptzcal::calib::io
