// The mock camera's renderer behind a module boundary: the pixels of a SyntheticFrameSource frame
// come from the calibration library's frame renderer (calib/vision/frame_renderer.h), which needs
// OpenCV; it lives in the shared module ptzcal_mock_camera.so (mock_renderer_module.cpp), loaded
// with dlopen at the first grab (base/module_loader.h), so that a mock-configured daemon maps
// OpenCV only once frames are wanted. Only plain types cross the boundary.
#pragma once

#include <cstdint>
#include <string>

#include "calib/core/camera_model.h"
#include "calib/core/distortion.h"
#include "calib/core/rotation.h"
#include "drivers/common/driver_error.h"
#include "drivers/common/image.h"

namespace ptzcal::drivers {

struct MockScene {
  uint64_t seed = 1;
  int panorama_width = 4096;
};

// One frame: the true camera and its orientation (the renderer's pan, tilt, roll, degrees).
struct MockView {
  calib::ImageSize image_size;
  calib::Intrinsics intrinsics;
  calib::Distortion distortion;
  calib::PanTiltRoll angles;
  int supersample = 2;
  double noise_sigma = 0.0;  // grey levels, drawn anew for every frame
  uint64_t noise_seed = 0;   // the frame's noise stream
  int frame_index = 0;
};

class MockRenderer {
 public:
  virtual ~MockRenderer() = default;
  // The frame as an 8-bit grey image. A view equal to the last one reuses its noise-free radiance
  // (a head at rest sees the same picture; only the noise is new).
  virtual Result<Image> Render(const MockView& view) = 0;
};

// The module and its entry point; the version in the name changes with anything above.
inline constexpr const char* kMockRendererModule = "ptzcal_mock_camera.so";
inline constexpr const char* kMockRendererEntry = "ptzcal_make_mock_renderer_v1";
// Returns a renderer the caller owns (delete through the virtual destructor), or null with *error.
using MakeMockRendererFn = MockRenderer*(const MockScene& scene, std::string* error);

}  // namespace ptzcal::drivers
