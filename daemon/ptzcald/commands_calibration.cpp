// The committed calibration's commands: calibration (the record, its history, or the zoom model's
// answer at one zoom) and export (the record, or one zoom as an OpenCV or ROS file).
#include "calib/io/export.h"
#include "daemon/ptzcald/commands.h"
#include "daemon/ptzcald/json_shapes.h"
#include "daemon/ptzcald/zoom_query.h"

namespace ptzcal::daemon {
namespace {

void CalibrationCmd(ServerState& s, const Call& call) {
  const nlohmann::json& args = call.request.args;
  auto history = OptionalInteger(args, "history");
  auto zoom = OptionalNumber(args, "zoom");
  auto zoom_raw = OptionalNumber(args, "zoom_raw");
  if (!history) return s.Fail(call, history.error());
  if (!zoom) return s.Fail(call, zoom.error());
  if (!zoom_raw) return s.Fail(call, zoom_raw.error());
  if (*history) {
    if (**history < 1 || **history > 10000)
      return s.Fail(call, Errc::kBadArgument, "argument 'history': must be in [1, 10000]");
    nlohmann::json list = nlohmann::json::array();
    for (const CalibrationRecord& rec : s.store.History(static_cast<size_t>(**history))) list.push_back(ToJson(rec));
    return s.Reply(call, {{"history", list}});
  }
  if (!s.store.current()) return s.Fail(call, Errc::kNoCalibration, "no calibration has been committed yet");
  const CalibrationRecord& cur = *s.store.current();
  if (!*zoom && !*zoom_raw) return s.Reply(call, {{"calibration", ToJson(cur)}});
  if (*zoom && *zoom_raw) return s.Fail(call, Errc::kBadArgument, "argument 'zoom': give zoom or zoom_raw, not both");
  Result<double> raw = *zoom ? RawFromZoom(**zoom, cur, s.capabilities) : Result<double>(**zoom_raw);
  if (!raw) return s.Fail(call, raw.error());
  auto answer = CalibrationAtRaw(cur, *raw, s.capabilities);
  if (!answer) return s.Fail(call, answer.error());
  if (*zoom) answer->calibration.zoom = **zoom;
  nlohmann::json at = ZoomAnswerJson(answer->calibration, answer->extrapolated);
  if (!*zoom && !answer->zoom_known) at.erase("zoom");
  s.Reply(call, {{"sequence", cur.sequence}, {"at", at}});
}

void Export(ServerState& s, const Call& call) {
  auto format = OptionalString(call.request.args, "format");
  auto zoom_raw = OptionalNumber(call.request.args, "zoom_raw");
  if (!format) return s.Fail(call, format.error());
  if (!zoom_raw) return s.Fail(call, zoom_raw.error());
  const std::string fmt = format->value_or("json");
  if (fmt != "json" && fmt != "opencv-yaml" && fmt != "ros-camera-info")
    return s.Fail(call, Errc::kBadArgument, "argument 'format': one of json, opencv-yaml, ros-camera-info");
  if (!s.store.current() || s.store.current()->zooms.empty())
    return s.Fail(call, Errc::kNoCalibration, "no calibration has been committed yet");
  const CalibrationRecord& cur = *s.store.current();
  if (fmt == "json") return s.Reply(call, {{"format", fmt}, {"content", ToJson(cur).dump(2) + "\n"}});
  const double raw = zoom_raw->value_or(s.last_position ? s.last_position->zoom_raw : cur.zooms.front().zoom_raw);
  auto answer = CalibrationAtRaw(cur, raw, s.capabilities);
  if (!answer) return s.Fail(call, answer.error());
  const ZoomCalibration& z = answer->calibration;
  calib::io::CameraCalibrationExport e;
  e.camera_name = "ptzcal";
  e.image_size = cur.image_size;
  e.intrinsics = z.intrinsics;
  e.distortion = z.distortion;
  calib::io::IntrinsicsStddev sd;
  sd.fx = z.stddev.fx;
  sd.fy = z.stddev.fy;
  sd.cx = z.stddev.cx;
  sd.cy = z.stddev.cy;
  e.stddev = sd;
  const std::string text = fmt == "opencv-yaml" ? calib::io::ToOpenCvYaml(e) : calib::io::ToRosCameraInfo(e);
  s.Reply(call, {{"format", fmt}, {"zoom_raw", raw}, {"content", text}});
}

constexpr CommandEntry kCalibrationCommands[] = {
    {"calibration", CalibrationCmd},
    {"export", Export},
};

}  // namespace

std::span<const CommandEntry> CalibrationCommands() { return kCalibrationCommands; }

}  // namespace ptzcal::daemon
