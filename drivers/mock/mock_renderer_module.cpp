// ptzcal_mock_camera.so: the MockRenderer over calib::vision::FrameRenderer (mock_renderer.h).
#include <opencv2/core.hpp>

#include <memory>
#include <optional>

#include "calib/vision/frame_renderer.h"
#include "drivers/common/image_cv.h"
#include "drivers/mock/mock_renderer.h"

namespace ptzcal::drivers {
namespace {

bool SameView(const MockView& a, const MockView& b) {
  return a.image_size.width == b.image_size.width && a.image_size.height == b.image_size.height &&
         a.intrinsics.fx == b.intrinsics.fx && a.intrinsics.fy == b.intrinsics.fy &&
         a.intrinsics.cx == b.intrinsics.cx && a.intrinsics.cy == b.intrinsics.cy &&
         a.intrinsics.skew == b.intrinsics.skew && a.distortion.model == b.distortion.model &&
         a.distortion.coeffs == b.distortion.coeffs && a.angles.pan_deg == b.angles.pan_deg &&
         a.angles.tilt_deg == b.angles.tilt_deg && a.angles.roll_deg == b.angles.roll_deg &&
         a.distortion.r2 == b.distortion.r2 && a.supersample == b.supersample;
}

class OpenCvMockRenderer final : public MockRenderer {
 public:
  explicit OpenCvMockRenderer(calib::vision::FrameRenderer renderer) : renderer_(std::move(renderer)) {}

  Result<Image> Render(const MockView& view) override {
    if (!last_view_ || !SameView(*last_view_, view)) {
      calib::vision::FrameSpec spec;
      spec.frame_index = view.frame_index;
      spec.image_size = view.image_size;
      spec.intrinsics = view.intrinsics;
      spec.distortion = view.distortion;
      spec.angles = view.angles;
      spec.supersample = view.supersample;
      spec.noise_sigma = 0.0;
      spec.keep_radiance = true;
      auto r = renderer_.Render(spec);
      if (!r) return MakeError(Errc::kDeviceError, "render: " + r.error().ToString());
      radiance_ = std::move(r->radiance);
      last_view_ = view;
    }
    cv::Mat noisy = radiance_.clone();
    if (view.noise_sigma > 0.0) {
      cv::RNG rng(view.noise_seed);
      cv::Mat noise(noisy.size(), CV_32F);
      rng.fill(noise, cv::RNG::NORMAL, 0.0, view.noise_sigma);
      noisy += noise;
    }
    cv::Mat grey;
    noisy.convertTo(grey, CV_8U);  // rounds to nearest and saturates
    return ImageFromMat(grey);
  }

 private:
  calib::vision::FrameRenderer renderer_;
  cv::Mat radiance_;
  std::optional<MockView> last_view_;
};

}  // namespace
}  // namespace ptzcal::drivers

extern "C" __attribute__((visibility("default"))) ptzcal::drivers::MockRenderer* ptzcal_make_mock_renderer_v1(
    const ptzcal::drivers::MockScene& scene, std::string* error) {
  static_assert(std::is_same_v<decltype(ptzcal_make_mock_renderer_v1), ptzcal::drivers::MakeMockRendererFn>);
  ptzcal::calib::vision::SceneOptions options;
  options.seed = scene.seed;
  options.panorama_width = scene.panorama_width;
  auto r = ptzcal::calib::vision::FrameRenderer::Create(options);
  if (!r) {
    *error = "synthetic scene: " + r.error().ToString();
    return nullptr;
  }
  return new ptzcal::drivers::OpenCvMockRenderer(std::move(*r));
}
