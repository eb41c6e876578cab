// Names of the parameters a camera motion can leave unobservable, as listed in every result of
// the self-calibration solvers and in the `unobservable` field of `ptzcal selfcal`:
// focal (the absolute focal length; the ratio stays), fx, fy, skew, principal_point, distortion,
// rotation. Hartley Section 12 (exceptional rotations), Kim-Hong Section 2.2 (pure zoom).
#pragma once

#include <string_view>

namespace ptzcal::calib::unobservable {

inline constexpr std::string_view kFocal = "focal";
inline constexpr std::string_view kFx = "fx";
inline constexpr std::string_view kFy = "fy";
inline constexpr std::string_view kSkew = "skew";
inline constexpr std::string_view kPrincipalPoint = "principal_point";
inline constexpr std::string_view kDistortion = "distortion";
inline constexpr std::string_view kRotation = "rotation";

}  // namespace ptzcal::calib::unobservable
