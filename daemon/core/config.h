// ptzcald's configuration: a TOML file (docs/config.md is the reference), parsed with toml++ and
// validated at start, with messages naming the offending key. Unknown keys are errors too, so a
// typo never silently leaves a limit at its default.
#pragma once

#include <array>
#include <expected>
#include <map>
#include <string>
#include <utility>
#include <vector>

#include "drivers/common/driver_options.h"

namespace ptzcal::daemon {

struct DaemonSection {
  std::string socket_path = "/run/ptzcal/ptzcald.sock";
  std::string state_directory = "/var/lib/ptzcal";
  std::string log_levels = "*:info";
  int max_clients = 64;
  int max_line_bytes = 65536;
};

// The PTZ head: a driver of the driver table (drivers/registry/registry.h) and its options, every
// other key of [ptz], validated against the driver's declaration (types, ranges, defaults filled).
struct PtzSection {
  std::string driver = "mock";
  drivers::OptionValues options;
};

// The frame source: `source` names an entry of the driver table's frame sources; its other keys
// but grab_timeout_ms are that source's options, validated like [ptz].
struct FramesSection {
  std::string source = "mock";
  int grab_timeout_ms = 2000;
  drivers::OptionValues options;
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
  // The head's reported angles as soft priors with this sigma; 0 (default): one step of the
  // head's encoder as it reports it (capabilities pan_step_deg / tilt_step_deg), or 0.5 deg when
  // the head does not report its step.
  double prior_sigma_deg = 0.0;
  double principal_point_sigma_px = 0.0;   // principal point prior around the image centre; 0: 3% of the diagonal
  double max_rms_px = 1.5;                 // validation before a result is committed
  double max_focal_change = 0.25;          // relative change from the previous calibration
  int settle_timeout_ms = 15000;           // wait-for-idle bound per move
  // A frame is grabbed, and a position used, only once the reported position has held still for
  // this long (job poses, `move` and `center` with wait): encoders that lag the motion, and
  // mechanics that ring after the motor stops, settle within it.
  int settle_interval_ms = 250;
  // Every move ends with an increasing motion of at least this much on each axis it moves
  // (pre-positioning below the target when needed, inside the soft limits), so that gear play is
  // always taken up the same way.
  double approach_deg = 0.5;
};

struct MonitorSection {
  bool enabled = true;
  double drift_threshold_px = 3.0;
  std::string action = "warn";  // warn | recalibrate
  int min_interval_s = 600;     // between monitor-triggered recalibrations
};

// Fleet telemetry (docs/telemetry.md): the metrics written for node_exporter's textfile
// collector every interval_s seconds, atomically; no file when textfile is empty.
struct TelemetrySection {
  std::string textfile;  // absolute path, e.g. /var/lib/prometheus/node-exporter/ptzcal.prom
  int interval_s = 15;
};

// The mock camera's hidden "true" camera (used when ptz.driver or frames.source is "mock").
// Each key's meaning is in docs/config.md; the defaults are the ideal head with a 3x lens.
struct MockSection {
  int width = 640;
  int height = 480;
  double focal_wide_px = 700.0;  // focal at zoom 0
  double focal_tele_px = 2100.0; // focal at zoom 1; geometric in between
  // (zoom, focal_px), zoom from 0 to 1, focal monotone; overrides focal_wide_px/focal_tele_px.
  std::vector<std::pair<double, double>> zoom_focal_table;
  double cx = 326.0;
  double cy = 236.0;
  std::array<double, 2> principal_point_shift_px{0.0, 0.0};  // at zoom 1, linear in zoom
  std::string distortion = "poly";
  std::vector<double> distortion_coeffs{-0.12, 0.02};
  std::vector<double> distortion_tele_coeffs;  // at zoom 1, linear in zoom; empty: constant
  double pan_encoder_scale = 1.0;   // reported = true * scale
  double tilt_encoder_scale = 1.0;  // reported = true * scale + tilt_encoder_offset_deg
  double tilt_encoder_offset_deg = 0.0;
  double collimation_deg = 0.0;     // base_from_cam = R_y(pan) R_z(trunnion) R_x(tilt)
  double trunnion_deg = 0.0;        //                 R_y(collimation) R_z(camera_roll)
  double camera_roll_deg = 0.0;
  double position_latency_ms = 0.0;
  double backlash_deg = 0.0;
  double max_speed_dps = 120.0;
  double zoom_raw_max = 16384.0;
  double noise_sigma = 1.0;  // grey levels
  unsigned seed = 1;
  int panorama_width = 4096;  // texel density of procedural movers (docs/config.md)
};

struct Config {
  DaemonSection daemon;
  PtzSection ptz;
  FramesSection frames;
  LimitsSection limits;
  RecalibrationSection recalibration;
  MonitorSection monitor;
  TelemetrySection telemetry;
  MockSection mock;
};

// Parses and validates TOML text; `origin` names the file in messages. The error is one line
// per problem: "ptzcald.toml: limits.pan_min_deg: expected a number, got string". Everything
// start-up checks is checked here, without opening a device: every key, every driver and
// frame-source option, and the rules between sections, so `ptzcald --check-config` passes exactly
// the files the daemon starts with.
std::expected<Config, std::string> ParseConfig(const std::string& toml_text, const std::string& origin);
std::expected<Config, std::string> LoadConfig(const std::string& path);

}  // namespace ptzcal::daemon
