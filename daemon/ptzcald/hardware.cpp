#include "daemon/ptzcald/hardware.h"

#include <array>
#include <cstdio>
#include <cstdlib>

#include "calib/io/atomic_file.h"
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

namespace {

// For the integration tests only (PTZCAL_MOCK_TRUTH_FILE): each time the daemon reads the
// position of a head whose true pose is known (the mock), the head's true pose (the output side of
// its axes) is written to that file, so that a test can check where the camera really points
// against the mock's hidden camera, never against the daemon's own model. The daemon itself never
// reads it.
class TruthRecordingPtz final : public drivers::PtzDriver {
 public:
  TruthRecordingPtz(std::unique_ptr<drivers::PtzDriver> mock, drivers::TruePoseFn true_pose, std::string path)
      : mock_(std::move(mock)), true_pose_(std::move(true_pose)), path_(std::move(path)) {}
  std::string Name() const override { return mock_->Name(); }
  drivers::Result<void> Open() override { return mock_->Open(); }
  void Close() override { mock_->Close(); }
  bool IsOpen() const override { return mock_->IsOpen(); }
  drivers::PtzCapabilities Capabilities() const override { return mock_->Capabilities(); }
  drivers::Result<void> MoveAbsolute(const drivers::AbsoluteMove& m) override { return mock_->MoveAbsolute(m); }
  drivers::Result<void> MoveRelative(const drivers::RelativeMove& m) override { return mock_->MoveRelative(m); }
  drivers::Result<void> MoveContinuous(const drivers::ContinuousMove& m) override { return mock_->MoveContinuous(m); }
  drivers::Result<void> Stop() override { return mock_->Stop(); }
  drivers::Result<void> Home() override { return mock_->Home(); }
  drivers::Result<void> WaitIdle(int timeout_ms) override { return mock_->WaitIdle(timeout_ms); }
  drivers::Result<drivers::PtzPosition> Position() override {
    auto p = mock_->Position();
    const drivers::TruePose t = true_pose_();
    char buf[160];
    std::snprintf(buf, sizeof buf, "{\"pan_deg\": %.12g, \"tilt_deg\": %.12g, \"zoom\": %.12g}\n", t.pan_deg, t.tilt_deg, t.zoom);
    (void)calib::io::WriteFileAtomic(path_, buf);
    return p;
  }

 private:
  std::unique_ptr<drivers::PtzDriver> mock_;
  drivers::TruePoseFn true_pose_;
  std::string path_;
};

}  // namespace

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
  if (const char* truth = std::getenv("PTZCAL_MOCK_TRUTH_FILE");
      truth && *truth && config.ptz.driver == "mock" && backend->true_pose)
    backend->driver = std::make_unique<TruthRecordingPtz>(std::move(backend->driver), backend->true_pose, truth);

  hw.simulated = std::move(backend->simulated);
  auto limited = std::make_unique<drivers::SoftLimitedPtz>(std::move(backend->driver), limits);
  hw.worker = std::make_unique<DeviceWorker>(std::move(limited), std::move(*frames));
  return hw;
}

}  // namespace ptzcal::daemon
