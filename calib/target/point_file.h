// Readers for planar-target point files in Zhang's layout (Zhang, "A flexible new technique for
// camera calibration", MSR-TR-98-71, the data Ma, Chen & Moore's Table II uses): whitespace-
// separated numbers read as consecutive (x, y) pairs, line by line. Zhang's files have 64 lines of
// 4 pairs (one square's corners); any even count per line is accepted. The model file holds the
// target coordinates (X, Y) on the plane Z = 0, each image file the pixels (u, v) of the same
// points in the same order. docs/target.md describes the format.
#pragma once

#include <Eigen/Core>
#include <string>
#include <string_view>
#include <vector>

#include "calib/core/error.h"

namespace ptzcal::calib {

// Parses the text of one point file. `name` (the path) is used in messages, which name it and the
// line: "data1.txt:12: 'abc' is not a number". Errors: kParse (a token that is not a finite
// number, an odd number of values on a line, no points at all).
Result<std::vector<Eigen::Vector2d>> ParsePointPairs(std::string_view text, std::string_view name);

// Reads and parses a file; kIo naming the path when it cannot be read.
Result<std::vector<Eigen::Vector2d>> ReadPointPairsFile(const std::string& path);

}  // namespace ptzcal::calib
