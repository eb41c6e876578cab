// Errors returned by the calibration library: every solver answers with a result or one of these,
// never NaN and never an exception (see DEVELOPERS.md, "std::expected for failures a caller must
// handle").
#pragma once

#include <expected>
#include <string>
#include <string_view>
#include <utility>

namespace ptzcal::calib {

enum class Errc {
  kInvalidArgument,      // caller's contract broken: sizes, ranges, options
  kTooFewPoints,         // fewer correspondences than the method needs
  kDegenerateInput,      // collinear or coincident points, repeated lines
  kDegenerateMotion,     // the camera motion cannot reveal what was asked (e.g. identical frames)
  kNotPositiveDefinite,  // a conic/IAC estimate that no real camera has
  kNonFinite,            // NaN or infinity in the input or on the way
  kNotInvertible,        // a distortion model whose r*f(r) is not monotonic over the image
  kNoConvergence,        // an iteration that hit its cap
  kSolverFailure,        // the nonlinear solver reported failure
  kParse,                // a malformed input file
  kIo,                   // reading or writing a file failed
};

constexpr std::string_view ToString(Errc code) {
  switch (code) {
    case Errc::kInvalidArgument: return "invalid argument";
    case Errc::kTooFewPoints: return "too few points";
    case Errc::kDegenerateInput: return "degenerate input";
    case Errc::kDegenerateMotion: return "degenerate motion";
    case Errc::kNotPositiveDefinite: return "not positive definite";
    case Errc::kNonFinite: return "non-finite value";
    case Errc::kNotInvertible: return "not invertible";
    case Errc::kNoConvergence: return "no convergence";
    case Errc::kSolverFailure: return "solver failure";
    case Errc::kParse: return "parse error";
    case Errc::kIo: return "i/o error";
  }
  return "unknown error";
}

struct Error {
  Errc code = Errc::kInvalidArgument;
  std::string message;

  // "degenerate motion: the two frames are related by a pure zoom"
  std::string ToString() const { return std::string(calib::ToString(code)) + ": " + message; }
};

template <typename T>
using Result = std::expected<T, Error>;

inline std::unexpected<Error> MakeError(Errc code, std::string message) {
  return std::unexpected<Error>(Error{code, std::move(message)});
}

}  // namespace ptzcal::calib
