// Synthetic pan-tilt(-zoom) image sets with exact ground truth, for the acceptance tests and the
// image self-calibration benchmark: a reference frame and frames around it on a grid of pan/tilt
// offsets given as fractions of the field of view (Hartley, "Self-calibration of stationary
// cameras", Section 3: a camera rotating about its centre), rendered by calib/vision's
// FrameRenderer, optionally with the difficulties of real sets (every one off by default, so the
// default sets stay what they were): moving objects covering part of every frame, independent
// movers, a scene at finite depth seen from a camera centre off the rotation axes (parallax), a
// flat textureless sky, exposure steps and vignetting changes between frames.
#pragma once

#include <cstdint>
#include <vector>

#include "calib/core/error.h"
#include "calib/imagecal/image_selfcal.h"
#include "calib/vision/frame_renderer.h"

namespace ptzcal::calib {

struct SyntheticZoomSetting {
  Intrinsics intrinsics = Intrinsics::SquarePixels(800.0, 320.0, 240.0);
  Distortion distortion;  // model none by default
  // Pan/tilt offsets of the frames at this setting, in fractions of this setting's horizontal and
  // vertical field of view (2 atan(w / 2f), 2 atan(h / 2f)), around the reference direction.
  std::vector<std::pair<double, double>> offsets_fov;
};

// A scene at finite depth instead of the panorama at infinity (off when far_m is 0): a backdrop
// plane at far_m in front of the reference direction, wide enough for every frame of the set,
// and `near_planes` square planes facing the rotation centre at depths log-uniform in
// [near_m, far_m / 2], at directions uniform over the set's field of view, each subtending
// 2 * atan of a half size drawn from [0.04, 0.12] of the reference setting's horizontal field of
// view. Together with SyntheticSetOptions::centre_offset_m, the frames show parallax.
struct SyntheticDepthScene {
  double near_m = 0.0;
  double far_m = 0.0;
  int near_planes = 14;
  int backdrop_texture_size = 2048;
};

// Objects moving independently of each other and of the scene (cars, birds): `count` textured
// discs at infinity (in front of every surface but planes) at directions uniform over the set's
// field of view, each of an angular radius drawn from radius_fov (fractions of the reference
// setting's horizontal field of view) and turning by a random rotation of speed_fov_per_frame
// (same unit) per frame index about a random axis.
struct SyntheticIndependentMovers {
  int count = 0;
  std::pair<double, double> radius_fov{0.03, 0.08};
  std::pair<double, double> speed_fov_per_frame{0.05, 0.15};
};

struct SyntheticSetOptions {
  ImageSize image_size{640, 480};
  std::vector<SyntheticZoomSetting> settings;  // settings[0].offsets_fov[0] is the reference frame
  double noise_sigma = 0.0;
  uint64_t seed = 1;
  // Fraction of every frame's area covered by a moving disc centred on it (0: none).
  double mover_fraction = 0.0;
  int panorama_width = 4096;
  int supersample = 2;
  SyntheticIndependentMovers independent_movers;
  SyntheticDepthScene depth;
  // The camera centre in the camera's own axes, metres (vision::FrameSpec::centre_offset_m):
  // off the rotation centre, so near surfaces move against far ones as the head turns.
  Eigen::Vector3d centre_offset_m = Eigen::Vector3d::Zero();
  // The flat, textureless sky (vision::FlatSky) above a horizon placed so that this fraction of
  // the set's pixels, averaged over its frames, shows sky (0: none). Frames above the reference
  // show more of it, frames below less.
  double sky_fraction = 0.0;
  // Per frame k, exposure_ev[k % size] and vignetting[k % size] (vision::FrameSpec); empty: 0.
  std::vector<double> exposure_ev;
  std::vector<double> vignetting;
};

struct SyntheticSet {
  std::vector<ImageFrame> frames;  // zoom_group = setting index; no hardware angles
  std::vector<vision::FrameGroundTruth> truth;
};

// A 3x3 grid of offsets (+-fraction, 0) with the centre (the reference) first.
std::vector<std::pair<double, double>> GridOffsets(double pan_fraction, double tilt_fraction);

// Errors: kInvalidArgument (no settings, a setting without frames, sky_fraction outside [0, 0.95],
// a depth scene with near_m not in (0, far_m / 2]) and the renderer's.
Result<SyntheticSet> RenderSyntheticSet(const SyntheticSetOptions& options);

}  // namespace ptzcal::calib
