// ptzcald's configuration: a TOML file (docs/config.md is the reference), parsed with toml++ and
// validated at start, with messages naming the offending key. Unknown keys are errors too, so a
// typo never silently leaves a limit at its default.
#pragma once

#include <expected>
#include <map>
#include <string>
#include <vector>

namespace ptzcal::daemon {

struct DaemonSection {
  std::string socket_path = "/run/ptzcal/ptzcald.sock";
  std::string state_directory = "/var/lib/ptzcal";
  std::string log_levels = "*:info";
  int max_clients = 64;
  int max_line_bytes = 65536;
};

// The PTZ head. driver: mock | pelco-d | visca | visca-ip | uvc | cia402. Every other key of the
// [ptz] table is passed to the driver as a string option (device, baud, address, host, port,
// model, can_interface, pan_node, tilt_node, simulate, ...).
struct PtzSection {
  std::string driver = "mock";
  std::map<std::string, std::string> options;
};

struct FramesSection {
  std::string source = "mock";  // mock | v4l2
  std::string device;           // v4l2: /dev/videoN
  std::string format = "auto";
  int width = 640;
  int height = 480;
  int grab_timeout_ms = 2000;
};

// Soft limits: the daemon never commands a move outside them (drivers/common/soft_limits.h).
struct LimitsSection {
  double pan_min_deg = -170.0;
  double pan_max_deg = 170.0;
  double tilt_min_deg = -30.0;
  double tilt_max_deg = 90.0;
  double zoom_min = 0.0;
  double zoom_max = 1.0;
  int max_continuous_ms = 10000;
};

struct RecalibrationSection {
  std::vector<double> zoom_settings{0.0};  // normalised zoom positions calibrated by a job
  int poses_per_zoom = 9;                  // the reference plus a ring around it
  double overlap = 0.4;                    // target overlap between the reference and a pose
  std::string distortion = "poly";         // none | poly | analytic | piecewise
  double prior_sigma_deg = 0.5;            // the head's reported angles as soft priors
  double principal_point_sigma_px = 0.0;   // principal point prior around the image centre; 0: 3% of the diagonal
  double max_rms_px = 1.5;                 // validation before a result is committed
  double max_focal_change = 0.25;          // relative change from the previous calibration
  int settle_timeout_ms = 15000;           // wait-for-idle bound per move
};

struct MonitorSection {
  bool enabled = true;
  double drift_threshold_px = 3.0;
  std::string action = "warn";  // warn | recalibrate
  int min_interval_s = 600;     // between monitor-triggered recalibrations
};

// The mock camera's hidden "true" camera (used when ptz.driver or frames.source is "mock").
struct MockSection {
  int width = 640;
  int height = 480;
  double focal_wide_px = 700.0;  // focal at zoom 0
  double focal_tele_px = 2100.0; // focal at zoom 1; geometric in between
  double cx = 326.0;
  double cy = 236.0;
  std::string distortion = "poly";
  std::vector<double> distortion_coeffs{-0.12, 0.02};
  double pan_encoder_scale = 1.0;   // reported = true * scale
  double tilt_encoder_scale = 1.0;
  double max_speed_dps = 120.0;
  double zoom_raw_max = 16384.0;
  double noise_sigma = 1.0;  // grey levels
  unsigned seed = 1;
  int panorama_width = 4096;  // the scene texture's width (its height is half)
};

struct Config {
  DaemonSection daemon;
  PtzSection ptz;
  FramesSection frames;
  LimitsSection limits;
  RecalibrationSection recalibration;
  MonitorSection monitor;
  MockSection mock;
};

// Parses and validates TOML text; `origin` names the file in messages. The error is one line
// per problem: "ptzcald.toml: limits.pan_min_deg: expected a number, got string".
std::expected<Config, std::string> ParseConfig(const std::string& toml_text, const std::string& origin);
std::expected<Config, std::string> LoadConfig(const std::string& path);

}  // namespace ptzcal::daemon
