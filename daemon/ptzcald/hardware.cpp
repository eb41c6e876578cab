#include "daemon/ptzcald/hardware.h"

#include <array>

#include "drivers/registry/registry.h"
#include "drivers/sim/sim_device.h"

namespace ptzcal::daemon {

Hardware::Hardware() = default;
Hardware::~Hardware() {
  if (worker) worker->Shutdown();
  worker.reset();  // before the simulated camera its driver talks to
}
Hardware::Hardware(Hardware&&) noexcept = default;
Hardware& Hardware::operator=(Hardware&&) noexcept = default;

drivers::SyntheticCamera MockCameraFromConfig(const MockSection& m) {
  drivers::SyntheticCamera c;
  c.image_size = {m.width, m.height};
  c.focal_wide_px = m.focal_wide_px;
  c.focal_tele_px = m.focal_tele_px;
  c.zoom_focal_table = m.zoom_focal_table;
  c.cx = m.cx;
  c.cy = m.cy;
  c.principal_point_shift_px = m.principal_point_shift_px;
  c.distortion.model = *calib::ParseDistortionModel(m.distortion);
  for (size_t i = 0; i < m.distortion_coeffs.size() && i < c.distortion.coeffs.size(); ++i)
    c.distortion.coeffs[i] = m.distortion_coeffs[i];
  if (!m.distortion_tele_coeffs.empty()) {
    std::array<double, calib::kMaxDistortionCoeffs> tele = c.distortion.coeffs;
    for (size_t i = 0; i < m.distortion_tele_coeffs.size() && i < tele.size(); ++i) tele[i] = m.distortion_tele_coeffs[i];
    c.distortion_tele_coeffs = tele;
  }
  c.collimation_deg = m.collimation_deg;
  c.trunnion_deg = m.trunnion_deg;
  c.camera_roll_deg = m.camera_roll_deg;
  c.noise_sigma = m.noise_sigma;
  c.scene_seed = m.seed;
  c.panorama_width = m.panorama_width;
  return c;
}

drivers::MockPtzOptions MockHeadFromConfig(const MockSection& m) {
  drivers::MockPtzOptions o;
  o.max_speed_dps = m.max_speed_dps;
  o.zoom_raw_max = m.zoom_raw_max;
  o.pan_encoder_scale = m.pan_encoder_scale;
  o.tilt_encoder_scale = m.tilt_encoder_scale;
  o.tilt_encoder_offset_deg = m.tilt_encoder_offset_deg;
  o.position_latency_ms = m.position_latency_ms;
  o.backlash_deg = m.backlash_deg;
  return o;
}

drivers::SoftLimits SoftLimitsFromConfig(const LimitsSection& l) {
  drivers::SoftLimits s;
  s.pan_deg = drivers::AxisRange{l.pan_min_deg, l.pan_max_deg};
  s.tilt_deg = drivers::AxisRange{l.tilt_min_deg, l.tilt_max_deg};
  s.zoom = drivers::AxisRange{l.zoom_min, l.zoom_max};
  s.max_continuous_ms = l.max_continuous_ms;
  return s;
}

drivers::Result<Hardware> MakeHardware(const Config& config, const HardwareContext& context) {
  const drivers::SoftLimits limits = SoftLimitsFromConfig(config.limits);
  if (auto v = drivers::ValidateSoftLimits(limits); !v) return std::unexpected(v.error());
  const drivers::PtzDriverSpec* driver = drivers::FindPtzDriver(config.ptz.driver);
  const drivers::FrameSourceSpec* source = drivers::FindFrameSource(config.frames.source);
  if (!driver || !source)
    return drivers::MakeError(drivers::Errc::kInvalidArgument, "configuration not validated by ParseConfig");

  Hardware hw;
  hw.mock_head = MockHeadFromConfig(config.mock);
  const drivers::SyntheticCamera mock_camera = MockCameraFromConfig(config.mock);
  drivers::DriverContext dc;
  dc.clock = context.clock;
  dc.serial_io = context.serial_io;
  dc.can_io = context.can_io;
  dc.v4l2_io = context.v4l2_io;
  dc.mock_head = &hw.mock_head;
  dc.mock_camera = &mock_camera;

  auto backend = drivers::MakePtzBackend(*driver, config.ptz.options, dc);
  if (!backend) return std::unexpected(backend.error());
  auto frames = drivers::MakeFrameSource(*source, config.frames.options, dc, backend->true_pose);
  if (!frames) return std::unexpected(frames.error());
  if (source->needs_true_pose) hw.mock_truth = mock_camera;

  hw.simulated = std::move(backend->simulated);
  auto limited = std::make_unique<drivers::SoftLimitedPtz>(std::move(backend->driver), limits);
  hw.worker = std::make_unique<DeviceWorker>(std::move(limited), std::move(*frames));
  return hw;
}

}  // namespace ptzcal::daemon
