// Synthetic pan-tilt(-zoom) image sets with exact ground truth, for the acceptance tests and the
// image self-calibration benchmark: a reference frame and frames around it on a grid of pan/tilt
// offsets given as fractions of the field of view (Hartley, "Self-calibration of stationary
// cameras", Section 3: a camera rotating about its centre), rendered by calib/vision's
// FrameRenderer, optionally with moving objects covering part of every frame.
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

struct SyntheticSetOptions {
  ImageSize image_size{640, 480};
  std::vector<SyntheticZoomSetting> settings;  // settings[0].offsets_fov[0] is the reference frame
  double noise_sigma = 0.0;
  uint64_t seed = 1;
  // Fraction of every frame's area covered by a moving disc centred on it (0: none).
  double mover_fraction = 0.0;
  int panorama_width = 4096;
  int supersample = 2;
};

struct SyntheticSet {
  std::vector<ImageFrame> frames;  // zoom_group = setting index; no hardware angles
  std::vector<vision::FrameGroundTruth> truth;
};

// A 3x3 grid of offsets (+-fraction, 0) with the centre (the reference) first.
std::vector<std::pair<double, double>> GridOffsets(double pan_fraction, double tilt_fraction);

// Errors: kInvalidArgument (no settings, a setting without frames) and the renderer's.
Result<SyntheticSet> RenderSyntheticSet(const SyntheticSetOptions& options);

}  // namespace ptzcal::calib
