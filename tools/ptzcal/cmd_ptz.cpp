// `ptzcal ptz`: PTZ bring-up on real hardware, or against the built-in simulated camera on a pty
// (--simulate). Every driver of the driver table (drivers/registry/registry.h) is offered, with
// its options spelt as flags (pan_node is --pan-node: drivers::FlagFromKey, the one place the two
// spellings meet) and validated by the table, exactly as ptzcald validates its [ptz] section.
// Every move goes through SoftLimitedPtz with the limits given by --pan-min ... --zoom-max.
// docs/serial.md and docs/hardware.md document the commands and the output format.
#include <cstdio>
#include <map>
#include <memory>
#include <set>
#include <string>
#include <thread>
#include <variant>
#include <vector>

#include "drivers/common/soft_limits.h"
#include "drivers/registry/registry.h"
#include "tools/ptzcal/command.h"

namespace ptzcal::tools {
namespace {

using drivers::Errc;
using drivers::PtzDriver;
using drivers::Result;

// Generated from the driver table, so it lists what the drivers really take.
void PrintUsage() {
  std::printf(
      "usage: ptzcal ptz --driver NAME [driver options] [limits] COMMAND [ARGS]\n"
      "       ptzcal ptz --simulate pelco-d|visca [options] COMMAND [ARGS]\n\n"
      "commands:\n"
      "  status                         capabilities and the reported position\n"
      "  move-abs PAN TILT [ZOOM]       degrees, zoom normalised 0..1 (or --zoom-raw N)\n"
      "  move-rel DPAN DTILT [DZOOM]    degrees, normalised zoom delta\n"
      "  move-cont PAN TILT [ZOOM]      signed speeds in [-1, 1], for --duration-ms, then stop\n"
      "  stop | home\n\n"
      "options: --speed F (0..1], --timeout-ms N, --no-wait, --duration-ms N, --zoom-raw N,\n"
      "  --pan-min/--pan-max/--tilt-min/--tilt-max D, --zoom-min/--zoom-max Z, --max-continuous-ms N\n\n"
      "drivers (the options are the [ptz] keys of ptzcald.toml, with - for _):\n");
  for (const auto* spec : drivers::PtzDriverTable()) {
    std::printf("  %s: %s\n", spec->name.c_str(), spec->summary.c_str());
    std::fputs(drivers::FormatOptionsHelp(drivers::PtzDriverOptions(*spec)).c_str(), stdout);
  }
}

void PrintPosition(const char* label, const drivers::PtzPosition& p) {
  std::printf("%s pan_deg=%.3f tilt_deg=%.3f zoom=%.4f zoom_raw=%.0f moving=%d\n", label, p.pan_deg, p.tilt_deg, p.zoom,
              p.zoom_raw, p.moving ? 1 : 0);
}

int Fail(const drivers::Error& e) {
  std::fprintf(stderr, "ptzcal ptz: %s\n", e.ToString().c_str());
  return e.code == Errc::kInvalidArgument ? kExitUsage : kExitFailure;
}

int Usage(const std::string& why) {
  std::fprintf(stderr, "ptzcal ptz: %s (see ptzcal ptz --help)\n", why.c_str());
  return kExitUsage;
}

bool ParseNumber(const std::string& s, double* out) {
  ArgParser p({}, {"v"});
  std::vector<std::string> args = {"--v", s};
  if (p.Parse(args)) return false;
  return !p.GetDouble("v", out).has_value();
}

// The options of this command itself (not of a driver).
const std::set<std::string> kCommandOptions = {"driver", "speed", "timeout-ms", "duration-ms", "zoom-raw",
                                               "pan-min", "pan-max", "tilt-min", "tilt-max", "zoom-min",
                                               "zoom-max", "max-continuous-ms"};

int RunPtz(std::span<const std::string> args) {
  // Every driver's options as flags: booleans take no value.
  std::set<std::string> options = kCommandOptions;
  std::set<std::string> flags = {"help", "no-wait"};
  for (const auto* spec : drivers::PtzDriverTable())
    for (const auto& o : drivers::PtzDriverOptions(*spec))
      (o.type == drivers::OptionType::kBoolean ? flags : options).insert(drivers::FlagFromKey(o.key));
  ArgParser a(std::vector<std::string>(flags.begin(), flags.end()), std::vector<std::string>(options.begin(), options.end()));
  if (auto e = a.Parse(args)) return Usage(*e);
  if (a.Has("help")) {
    PrintUsage();
    return kExitOk;
  }

  // --simulate NAME implies --driver NAME.
  std::string driver_name = a.Get("driver").value_or(a.Get("simulate").value_or(""));
  if (driver_name.empty()) return Usage("--driver NAME is required");
  const drivers::PtzDriverSpec* spec = drivers::FindPtzDriver(driver_name);
  if (!spec) return Usage("unknown driver '" + driver_name + "'");
  drivers::OptionInputs inputs;
  std::set<std::string> own;
  for (const auto& o : drivers::PtzDriverOptions(*spec)) {
    const std::string flag = drivers::FlagFromKey(o.key);
    own.insert(flag);
    // A driver option spelt like one of this command's (onvif's timeout_ms) is the command's here:
    // the driver keeps its default.
    if (!a.Has(flag) || kCommandOptions.count(flag)) continue;
    if (o.type == drivers::OptionType::kBoolean) inputs[o.key] = drivers::OptionInput{drivers::OptionValue(true)};
    else inputs[o.key] = drivers::OptionInput{drivers::OptionValue(*a.Get(flag)), true};
  }
  for (const auto& f : options)
    if (!kCommandOptions.count(f) && !own.count(f) && a.Has(f))
      return Usage("--" + f + " is not an option of driver '" + spec->name + "'");
  for (const auto& f : flags)
    if (f != "help" && f != "no-wait" && !own.count(f) && a.Has(f))
      return Usage("--" + f + " is not an option of driver '" + spec->name + "'");
  auto validated = drivers::ValidatePtzOptions(*spec, inputs);
  if (auto* issues = std::get_if<drivers::OptionIssues>(&validated)) {
    std::string why;
    for (const auto& i : *issues) why += (why.empty() ? "" : "; ") + ("--" + drivers::FlagFromKey(i.key) + ": " + i.message);
    return Usage(why);
  }
  auto backend = drivers::MakePtzBackend(*spec, std::get<drivers::OptionValues>(validated), drivers::DriverContext{});
  if (!backend) return Fail(backend.error());

  const auto& pos = a.Positionals();
  if (pos.empty()) return Usage("no command");
  const std::string cmd = pos[0];

  drivers::SoftLimits limits;
  auto range = [&](const char* lo, const char* hi, std::optional<drivers::AxisRange>* out) -> std::optional<std::string> {
    if (!a.Has(lo) && !a.Has(hi)) return std::nullopt;
    drivers::AxisRange r{-1e9, 1e9};
    if (std::string(lo) == "zoom-min") r = {0.0, 1.0};
    if (auto e = a.GetDouble(lo, &r.min)) return e;
    if (auto e = a.GetDouble(hi, &r.max)) return e;
    *out = r;
    return std::nullopt;
  };
  if (auto e = range("pan-min", "pan-max", &limits.pan_deg)) return Usage(*e);
  if (auto e = range("tilt-min", "tilt-max", &limits.tilt_deg)) return Usage(*e);
  if (auto e = range("zoom-min", "zoom-max", &limits.zoom)) return Usage(*e);
  long max_cont = 0;
  if (auto e = a.GetInt("max-continuous-ms", &max_cont)) return Usage(*e);
  limits.max_continuous_ms = static_cast<int>(max_cont);
  if (auto v = drivers::ValidateSoftLimits(limits); !v) return Fail(v.error());
  drivers::SoftLimitedPtz ptz(std::move(backend->driver), limits);

  double speed = 1.0;
  if (auto e = a.GetDouble("speed", &speed)) return Usage(*e);
  if (speed <= 0 || speed > 1) return Usage("--speed must be in (0, 1]");
  long timeout_ms = 30000, duration_ms = 1000;
  if (auto e = a.GetInt("timeout-ms", &timeout_ms)) return Usage(*e);
  if (auto e = a.GetInt("duration-ms", &duration_ms)) return Usage(*e);
  if (timeout_ms < 0 || duration_ms < 0) return Usage("times must be non-negative");
  bool wait = !a.Has("no-wait");

  std::vector<double> nums;
  for (size_t i = 1; i < pos.size(); ++i) {
    double v = 0;
    if (!ParseNumber(pos[i], &v)) return Usage("'" + pos[i] + "' is not a number");
    nums.push_back(v);
  }
  auto want = [&](size_t lo, size_t hi) { return nums.size() >= lo && nums.size() <= hi; };

  if (auto r = ptz.Open(); !r) return Fail(r.error());
  std::printf("driver %s\n", ptz.Name().c_str());
  Result<void> result;
  if (cmd == "status") {
    if (!nums.empty()) return Usage("status takes no arguments");
    auto c = ptz.Capabilities();
    std::printf("capabilities pan_deg=[%.3f,%.3f] tilt_deg=[%.3f,%.3f] zoom_raw=[%.0f,%.0f] reports_position=%d "
                "pan_step_deg=%.5f tilt_step_deg=%.5f\n",
                c.pan_deg.min, c.pan_deg.max, c.tilt_deg.min, c.tilt_deg.max, c.zoom_raw.min, c.zoom_raw.max,
                c.reports_position ? 1 : 0, c.pan_step_deg, c.tilt_step_deg);
    auto p = ptz.Position();
    if (!p) return Fail(p.error());
    PrintPosition("position", *p);
    return kExitOk;
  } else if (cmd == "move-abs") {
    if (!want(2, 3)) return Usage("move-abs PAN TILT [ZOOM]");
    drivers::AbsoluteMove m;
    m.pan_deg = nums[0];
    m.tilt_deg = nums[1];
    if (nums.size() == 3) m.zoom = nums[2];
    if (a.Has("zoom-raw")) {
      double raw = 0;
      if (auto e = a.GetDouble("zoom-raw", &raw)) return Usage(*e);
      m.zoom_raw = raw;
    }
    m.speed = speed;
    result = ptz.MoveAbsolute(m);
  } else if (cmd == "move-rel") {
    if (!want(2, 3)) return Usage("move-rel DPAN DTILT [DZOOM]");
    drivers::RelativeMove m;
    m.pan_deg = nums[0];
    m.tilt_deg = nums[1];
    m.zoom = nums.size() == 3 ? nums[2] : 0.0;
    m.speed = speed;
    result = ptz.MoveRelative(m);
  } else if (cmd == "move-cont") {
    if (!want(2, 3)) return Usage("move-cont PAN_SPEED TILT_SPEED [ZOOM_SPEED]");
    drivers::ContinuousMove m;
    m.pan_speed = nums[0];
    m.tilt_speed = nums[1];
    m.zoom_speed = nums.size() == 3 ? nums[2] : 0.0;
    result = ptz.MoveContinuous(m);
    if (result) {
      auto until = std::chrono::steady_clock::now() + std::chrono::milliseconds(duration_ms);
      while (result && std::chrono::steady_clock::now() < until && ptz.continuous_active()) {
        auto s = ptz.Service();
        if (!s) result = std::unexpected(s.error());
        std::this_thread::sleep_for(std::chrono::milliseconds(20));  // the service period
      }
      if (result && ptz.continuous_active()) result = ptz.Stop();
    }
  } else if (cmd == "stop") {
    if (!nums.empty()) return Usage("stop takes no arguments");
    result = ptz.Stop();
  } else if (cmd == "home") {
    if (!nums.empty()) return Usage("home takes no arguments");
    result = ptz.Home();
  } else {
    return Usage("unknown command '" + cmd + "'");
  }
  if (!result) return Fail(result.error());
  if (wait) {
    if (auto w = ptz.WaitIdle(static_cast<int>(timeout_ms)); !w && w.error().code != Errc::kNotSupported) return Fail(w.error());
  }
  if (ptz.Capabilities().reports_position) {
    auto p = ptz.Position();
    if (!p) return Fail(p.error());
    PrintPosition("position", *p);
  }
  return kExitOk;
}

RegisterCommand register_ptz("ptz", "PTZ bring-up: status, moves, stop, home (every driver, --simulate)", RunPtz);

}  // namespace
}  // namespace ptzcal::tools
