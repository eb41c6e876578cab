// The daemon's own commands: status, subscribe, reload (also on SIGHUP), log-level, metrics.
#include "daemon/core/log.h"
#include "daemon/ptzcald/commands.h"
#include "daemon/ptzcald/json_shapes.h"
#include "daemon/ptzcald/telemetry.h"

namespace ptzcal::daemon {
namespace {

PTZCAL_LOG_CATEGORY(kLog, "Server");

const std::set<std::string> kTopics = {"position", "progress", "calibration", "drift"};

// What went wrong opening the devices, and what is wrong with them now (a camera stream that
// dropped and is reconnecting says so while it lasts).
std::string DeviceError(const ServerState& s) {
  std::string e = s.last_device_error;
  if (const std::string fault = s.worker.frames_fault(); !fault.empty()) {
    if (!e.empty()) e += "; ";
    e += "frames: ";
    e += fault;
  }
  return e;
}

void Status(ServerState& s, const Call& call) {
  nlohmann::json j{{"release", s.options.release},
                   {"proto_major", kProtoMajor},
                   {"proto_minor", kProtoMinor},
                   {"uptime_s", (s.now_ms() - s.started_ms) / 1000},
                   {"ptz", s.worker.ptz_name()},
                   {"frames", s.worker.frames_name()},
                   {"clients", s.out.ClientCount()},
                   {"device_error", DeviceError(s)}};
  if (s.last_position) j["position"] = PositionJson(*s.last_position);
  if (s.capabilities) j["capabilities"] = CapabilitiesJson(*s.capabilities);
  if (s.last_drift) j["drift"] = {{"disagreement_px", s.last_drift->disagreement_px}, {"matches", s.last_drift->matches}};
  if (s.job) {
    j["job"] = {{"id", s.job->id}, {"state", "running"}, {"progress", s.job->last_progress}};
  } else if (!s.last_job_result.is_null()) {
    j["job"] = s.last_job_result;
  }
  if (const auto& cur = s.store.current())
    j["calibration"] = {{"sequence", cur->sequence}, {"committed_at", cur->committed_at}, {"zoom_settings", cur->zooms.size()}};
  if (!s.store.load_warning().empty()) j["state_warning"] = s.store.load_warning();
  j["limits"] = LimitsJson(s.options.config.limits);
  s.Reply(call, j);
}

void Subscribe(ServerState& s, const Call& call) {
  auto it = call.request.args.find("events");
  if (it == call.request.args.end() || !it->is_array())
    return s.Fail(call, Errc::kBadArgument, "argument 'events': expected an array of position, progress, calibration, drift");
  std::set<std::string> subs;
  for (const auto& e : *it) {
    if (!e.is_string() || !kTopics.count(e.get<std::string>()))
      return s.Fail(call, Errc::kBadArgument, "argument 'events': unknown event " + e.dump());
    subs.insert(e.get<std::string>());
  }
  s.out.SetSubscriptions(call.client, subs);
  s.Reply(call, {{"events", subs}});
}

void LogLevelCmd(ServerState& s, const Call& call) {
  constexpr const char* kLevels = "argument 'level': one of error, warning, notice, info, debug";
  auto level = OptionalString(call.request.args, "level");
  auto category = OptionalString(call.request.args, "category");
  if (!category) return s.Fail(call, category.error());
  LogLevel l;
  if (!level || !*level || !ParseLogLevel(**level, &l)) return s.Fail(call, Errc::kBadArgument, kLevels);
  const std::string cat = category->value_or("*");
  if (!SetLogLevel(cat, l)) return s.Fail(call, Errc::kNotFound, "no log category '" + cat + "'");
  s.Reply(call, {{"category", cat}, {"level", ToString(l)}});
}

// The Prometheus text of the fleet metrics (docs/telemetry.md).
void Metrics(ServerState& s, const Call& call) {
  s.Reply(call, {{"format", "prometheus-text"}, {"content", RenderMetrics(s)}});
}

constexpr CommandEntry kAdminCommands[] = {
    {"status", Status},
    {"subscribe", Subscribe},
    {"reload", ReloadConfiguration},
    {"log-level", LogLevelCmd},
    {"metrics", Metrics},
};

}  // namespace

std::span<const CommandEntry> AdminCommands() { return kAdminCommands; }

void ReloadConfiguration(ServerState& s, const Call& call) {
  if (s.options.config_path.empty())
    return s.Reply(call, {{"reloaded", false}, {"reason", "started without a configuration file"}});
  auto cfg = LoadConfig(s.options.config_path);
  if (!cfg) {
    PTZCAL_LOG(kLog, kError) << "reload refused: " << cfg.error();
    return s.Fail(call, Errc::kBadArgument, "configuration not reloaded: " + cfg.error());
  }
  // What needs a restart (devices, socket, state) is kept and reported.
  const Config& now = s.options.config;
  std::vector<std::string> restart;
  if (cfg->ptz.driver != now.ptz.driver || cfg->ptz.options != now.ptz.options) restart.push_back("ptz");
  if (cfg->frames.source != now.frames.source || cfg->frames.options != now.frames.options) restart.push_back("frames");
  if (cfg->daemon.socket_path != now.daemon.socket_path) restart.push_back("daemon.socket");
  if (cfg->daemon.state_directory != now.daemon.state_directory) restart.push_back("daemon.state_directory");
  const LimitsSection &a = cfg->limits, &b = now.limits;
  if (a.pan_min_deg != b.pan_min_deg || a.pan_max_deg != b.pan_max_deg || a.tilt_min_deg != b.tilt_min_deg ||
      a.tilt_max_deg != b.tilt_max_deg || a.zoom_min != b.zoom_min || a.zoom_max != b.zoom_max)
    restart.push_back("limits");  // the soft limits live in the driver decorator, built at start
  Config next = *cfg;
  next.ptz = now.ptz;
  next.frames = now.frames;
  next.daemon.socket_path = now.daemon.socket_path;
  next.daemon.state_directory = now.daemon.state_directory;
  next.limits = now.limits;
  s.options.config = next;
  std::string err;
  ApplyLogLevels(s.options.config.daemon.log_levels, &err);
  PTZCAL_LOG(kLog, kNotice) << "configuration reloaded";
  s.Reply(call, {{"reloaded", true}, {"needs_restart", restart}});
}

}  // namespace ptzcal::daemon
