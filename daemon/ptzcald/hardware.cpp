#include "daemon/ptzcald/hardware.h"

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <functional>
#include <map>

#include "calib/io/atomic_file.h"

#include "drivers/common/soft_limits.h"
#include "drivers/sim/sim_pelco_d.h"
#include "drivers/sim/sim_visca.h"
#include "drivers/visca/visca_models.h"
#include "tools/ptzcal/command.h"
#include "tools/ptzcal/ptz_driver_makers.h"
#include "drivers/mock/mock_ptz.h"
#include "drivers/v4l2/pixel_format.h"
#include "drivers/v4l2/v4l2_capture.h"

namespace ptzcal::daemon {

Hardware::Hardware() = default;
Hardware::~Hardware() {
  if (worker) worker->Shutdown();
}
Hardware::Hardware(Hardware&&) noexcept = default;
Hardware& Hardware::operator=(Hardware&&) noexcept = default;

namespace {

// Builds a driver with the same maker as `ptzcal ptz --driver NAME`: the [ptz] keys are that
// command's option names (docs/serial.md, docs/hardware.md), turned into "--key value".
std::expected<std::unique_ptr<drivers::PtzDriver>, std::string> MakeRealDriver(
    const std::string& name, const std::map<std::string, std::string>& options) {
  const tools::PtzDriverMaker* maker = tools::FindPtzDriverMaker(name);
  if (!maker) return std::unexpected("ptz.driver '" + name + "' is not built into this ptzcald");
  std::vector<std::string> args;
  for (const auto& [key, value] : options) {
    if (key == "simulate") continue;
    const bool is_flag = std::find(maker->flags.begin(), maker->flags.end(), key) != maker->flags.end();
    const bool is_option = std::find(maker->options.begin(), maker->options.end(), key) != maker->options.end();
    if (!is_flag && !is_option) return std::unexpected("ptz." + key + ": not an option of driver '" + name + "'");
    if (is_flag) {
      if (value == "true") args.push_back("--" + key);
      else if (value != "false") return std::unexpected("ptz." + key + ": expected true or false");
    } else {
      args.push_back("--" + key);
      args.push_back(value);
    }
  }
  tools::ArgParser parser(maker->flags, maker->options);
  if (auto err = parser.Parse(args)) return std::unexpected("ptz: " + *err);
  auto d = maker->make(parser);
  if (!d) return std::unexpected("ptz: " + d.error().ToString());
  return std::move(*d);
}

// For the integration tests only (PTZCAL_MOCK_TRUTH_FILE): each time the daemon reads the mock
// head's position, the head's true pose (the output side of its axes) is written to that file, so
// that a test can check where the camera really points against the mock's hidden camera, never
// against the daemon's own model. The daemon itself never reads it.
class TruthRecordingPtz final : public drivers::PtzDriver {
 public:
  TruthRecordingPtz(std::unique_ptr<drivers::MockPtz> mock, std::string path) : mock_(std::move(mock)), path_(std::move(path)) {}
  drivers::MockPtz* mock() { return mock_.get(); }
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
    const drivers::MockPose t = mock_->TruePose();
    char buf[160];
    std::snprintf(buf, sizeof buf, "{\"pan_deg\": %.12g, \"tilt_deg\": %.12g, \"zoom\": %.12g}\n", t.pan_deg, t.tilt_deg, t.zoom);
    (void)calib::io::WriteFileAtomic(path_, buf);
    return p;
  }

 private:
  std::unique_ptr<drivers::MockPtz> mock_;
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

drivers::SoftLimits SoftLimitsFromConfig(const LimitsSection& l) {
  drivers::SoftLimits s;
  s.pan_deg = drivers::AxisRange{l.pan_min_deg, l.pan_max_deg};
  s.tilt_deg = drivers::AxisRange{l.tilt_min_deg, l.tilt_max_deg};
  s.zoom = drivers::AxisRange{l.zoom_min, l.zoom_max};
  s.max_continuous_ms = l.max_continuous_ms;
  return s;
}

std::expected<Hardware, std::string> MakeHardware(const Config& config, drivers::Clock* clock) {
  const drivers::SoftLimits limits = SoftLimitsFromConfig(config.limits);
  if (auto v = drivers::ValidateSoftLimits(limits); !v) return std::unexpected("limits: " + v.error().ToString());

  Hardware hw;
  std::unique_ptr<drivers::PtzDriver> ptz;
  std::unique_ptr<drivers::FrameSource> frames;
  drivers::MockPtz* mock = nullptr;
  std::function<drivers::MockPose()> sim_pose;

  if (config.ptz.driver == "mock") {
    drivers::MockPtzOptions o;
    o.max_speed_dps = config.mock.max_speed_dps;
    o.zoom_raw_max = config.mock.zoom_raw_max;
    o.pan_encoder_scale = config.mock.pan_encoder_scale;
    o.tilt_encoder_scale = config.mock.tilt_encoder_scale;
    o.tilt_encoder_offset_deg = config.mock.tilt_encoder_offset_deg;
    o.position_latency_ms = config.mock.position_latency_ms;
    o.backlash_deg = config.mock.backlash_deg;
    hw.mock_head = o;
    auto m = std::make_unique<drivers::MockPtz>(o, clock);
    mock = m.get();
    if (const char* truth = std::getenv("PTZCAL_MOCK_TRUTH_FILE"); truth && *truth)
      ptz = std::make_unique<TruthRecordingPtz>(std::move(m), truth);
    else
      ptz = std::move(m);
  } else {
    std::map<std::string, std::string> options = config.ptz.options;
    if (auto sim = options.find("simulate"); sim != options.end()) {
      // The built-in simulated camera on a pty, driven by the real driver over the real termios
      // path; the mock frame source follows its true pose.
      if (sim->second == "visca" && config.ptz.driver == "visca") {
        auto cam = std::make_unique<drivers::sim::SimViscaCamera>();
        if (auto r = cam->Start(); !r) return std::unexpected("simulated VISCA camera: " + r.error().ToString());
        drivers::sim::SimViscaCamera* c = cam.get();
        const double zmax = std::max(1.0, static_cast<double>(drivers::visca::FindViscaModel("evi-d70")->zoom_tele));
        sim_pose = [c, zmax] { return drivers::MockPose{c->pan_deg(), c->tilt_deg(), c->zoom_raw() / zmax}; };
        options["device"] = cam->device_path();
        hw.simulated = std::move(cam);
      } else if (sim->second == "pelco-d" && config.ptz.driver == "pelco-d") {
        auto dome = std::make_unique<drivers::sim::SimPelcoDDome>();
        if (auto r = dome->Start(); !r) return std::unexpected("simulated Pelco-D dome: " + r.error().ToString());
        drivers::sim::SimPelcoDDome* d = dome.get();
        sim_pose = [d] { return drivers::MockPose{d->pan_deg(), d->tilt_deg(), d->zoom_raw() / 0x8540}; };
        options["device"] = dome->device_path();
        hw.simulated = std::move(dome);
      } else {
        return std::unexpected("ptz.simulate: '" + sim->second + "' needs ptz.driver '" + sim->second +
                               "' (pelco-d or visca)");
      }
    }
    auto d = MakeRealDriver(config.ptz.driver, options);
    if (!d) return std::unexpected(d.error());
    ptz = std::move(*d);
  }

  if (config.frames.source == "mock") {
    hw.mock_truth = MockCameraFromConfig(config.mock);
    std::function<drivers::MockPose()> pose;
    if (mock) pose = [mock] { return mock->TruePose(); };
    else if (sim_pose) pose = sim_pose;
    else return std::unexpected("frames.source 'mock' renders what the mock head or a simulated camera points at: use ptz.driver 'mock' or ptz.simulate");
    frames = std::make_unique<drivers::SyntheticFrameSource>(*hw.mock_truth, pose, clock);
  } else if (config.frames.source == "v4l2") {
    drivers::V4l2CaptureOptions o;
    o.device = config.frames.device;
    o.width = config.frames.width;
    o.height = config.frames.height;
    if (config.frames.format != "auto") {
      auto fourcc = drivers::FourccFromString(config.frames.format);
      if (!fourcc) return std::unexpected("frames.format: '" + config.frames.format + "' is not a V4L2 pixel format");
      o.fourcc = *fourcc;
    }
    frames = std::make_unique<drivers::V4l2Capture>(o);
  } else {
    return std::unexpected("frames.source '" + config.frames.source + "' is unknown");
  }

  auto limited = std::make_unique<drivers::SoftLimitedPtz>(std::move(ptz), limits);
  hw.worker = std::make_unique<DeviceWorker>(std::move(limited), std::move(frames));
  return hw;
}

}  // namespace ptzcal::daemon
