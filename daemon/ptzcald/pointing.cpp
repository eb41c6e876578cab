#include "daemon/ptzcald/pointing.h"

#include <cmath>

#include "calib/zoom/zoom_model.h"

namespace ptzcal::daemon {

std::expected<PointingModel, std::string> PointingModelAt(const CalibrationRecord& record, double zoom_raw) {
  if (record.zooms.empty()) return std::unexpected(std::string("the calibration has no zoom settings"));
  std::vector<calib::ZoomSetting> settings;
  for (const ZoomCalibration& z : record.zooms) settings.push_back({z.zoom_raw, z.intrinsics, z.distortion, z.stddev});
  auto model = calib::ZoomModel::Fit(std::move(settings));
  if (!model) return std::unexpected("zoom model: " + model.error().message);
  const calib::ZoomModelQuery q = model->At(zoom_raw);
  PointingModel m;
  m.lens = {record.image_size, q.intrinsics, q.distortion};
  if (record.head) {
    // Unpinned terms hold their ideal values (HeadRecord): the geometry is used as stored.
    m.head = record.head->geometry;
  } else {
    // A record without a head: the ideal head with the nearest setting's encoder scales.
    const ZoomCalibration* nearest = &record.zooms.front();
    for (const ZoomCalibration& z : record.zooms)
      if (std::abs(z.zoom_raw - zoom_raw) < std::abs(nearest->zoom_raw - zoom_raw)) nearest = &z;
    m.head.pan_scale = nearest->pan_scale;
    m.head.tilt_scale = nearest->tilt_scale;
  }
  return m;
}

std::expected<CenterTarget, std::pair<CenterError, std::string>> PlanCenter(const PointingModel& model,
                                                                          const drivers::PtzPosition& current,
                                                                          const Eigen::Vector2d& pixel,
                                                                          double pan_step_deg, double tilt_step_deg) {
  const calib::ImageSize& size = model.lens.image_size;
  if (!(pixel.x() >= 0 && pixel.x() <= size.width && pixel.y() >= 0 && pixel.y() <= size.height))
    return std::unexpected(std::pair{CenterError::kPixelOutsideFrame,
                                     "pixel (" + std::to_string(pixel.x()) + ", " + std::to_string(pixel.y()) +
                                         ") is outside the " + std::to_string(size.width) + "x" +
                                         std::to_string(size.height) + " frame"});
  const calib::ReportedPose now{current.pan_deg, current.tilt_deg};
  auto dir = calib::DirectionOfPixel(model.head, model.lens, now, pixel);
  if (!dir) return std::unexpected(std::pair{CenterError::kNoSolution, "direction of the pixel: " + dir.error().message});
  auto pose = calib::PoseCentring(model.head, *dir, current.pan_deg);
  if (!pose) return std::unexpected(std::pair{CenterError::kNoSolution, "pose: " + pose.error().message});
  CenterTarget out;
  out.target = *pose;
  auto round_to = [](double v, double step) { return step > 0 ? std::round(v / step) * step : v; };
  const calib::ReportedPose reached{round_to(pose->pan_deg, pan_step_deg), round_to(pose->tilt_deg, tilt_step_deg)};
  const Eigen::Vector2d pp(model.lens.intrinsics.cx, model.lens.intrinsics.cy);
  if (auto landed = calib::PixelOfDirection(model.head, model.lens, reached, *dir)) out.predicted_residual_px = (*landed - pp).norm();
  return out;
}

std::optional<Eigen::Vector2d> ProjectPose(const PointingModel& model, const drivers::PtzPosition& current,
                                           const calib::ReportedPose& other) {
  return calib::ProjectOpticalAxis(model.head, model.lens, {current.pan_deg, current.tilt_deg}, other);
}

}  // namespace ptzcal::daemon
