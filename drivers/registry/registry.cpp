#include "drivers/registry/registry.h"

#include "drivers/can/cia402_spec.h"
#include "drivers/mock/mock_spec.h"
#include "drivers/onvif/onvif_spec.h"
#include "drivers/pelco_d/pelco_d_spec.h"
#include "drivers/rtsp/rtsp_spec.h"
#include "drivers/sim/sim_device.h"
#include "drivers/sim/simulate_option.h"
#include "drivers/uvc/uvc_spec.h"
#include "drivers/visca/visca_spec.h"

namespace ptzcal::drivers {
namespace {

std::string Owner(const PtzDriverSpec& spec) { return "driver '" + spec.name + "'"; }

}  // namespace

const std::vector<const PtzDriverSpec*>& PtzDriverTable() {
  static const std::vector<const PtzDriverSpec*> table = {
      &MockDriverSpec(), &PelcoDDriverSpec(), &ViscaDriverSpec(), &ViscaIpDriverSpec(),
      &UvcDriverSpec(),  &Cia402DriverSpec(), &OnvifDriverSpec(),
  };
  return table;
}

const std::vector<const FrameSourceSpec*>& FrameSourceTable() {
  static const std::vector<const FrameSourceSpec*> table = {&MockFrameSourceSpec(), &V4l2FrameSourceSpec(),
                                                                 &RtspFrameSourceSpec()};
  return table;
}

const PtzDriverSpec* FindPtzDriver(std::string_view name) {
  for (const auto* s : PtzDriverTable())
    if (s->name == name) return s;
  return nullptr;
}

const FrameSourceSpec* FindFrameSource(std::string_view name) {
  for (const auto* s : FrameSourceTable())
    if (s->name == name) return s;
  return nullptr;
}

std::vector<std::string> PtzDriverNames() {
  std::vector<std::string> v;
  for (const auto* s : PtzDriverTable()) v.push_back(s->name);
  return v;
}

std::vector<std::string> FrameSourceNames() {
  std::vector<std::string> v;
  for (const auto* s : FrameSourceTable()) v.push_back(s->name);
  return v;
}

std::vector<OptionSpec> PtzDriverOptions(const PtzDriverSpec& spec) {
  std::vector<OptionSpec> options = spec.options;
  if (!spec.simulation.empty()) options.push_back(sim::SimulateOption(spec.simulation));
  return options;
}

std::variant<OptionValues, OptionIssues> ValidatePtzOptions(const PtzDriverSpec& spec, const OptionInputs& inputs) {
  OptionInputs in = inputs;
  OptionIssues issues;
  const auto simulate = inputs.find(sim::kSimulateKey);
  const bool simulated = simulate != inputs.end() && !spec.simulation.empty();
  if (simulated) {
    // The simulated camera provides the device; a device given too would be ignored.
    if (in.count("device")) issues.push_back({"device", "not with simulate: the simulated camera is the device"});
    in["device"] = OptionInput{OptionValue(std::string("(simulated)"))};
    const auto* protocol = std::get_if<std::string>(&simulate->second.value);
    if (protocol && *protocol == spec.simulation)
      for (const auto& [k, v] : sim::SimulationDefaults(*protocol))
        if (!in.count(k)) in[k] = v;
  }
  auto checked = ValidateOptions(PtzDriverOptions(spec), in, Owner(spec));
  if (auto* bad = std::get_if<OptionIssues>(&checked)) {
    issues.insert(issues.end(), bad->begin(), bad->end());
    return issues;
  }
  OptionValues values = std::get<OptionValues>(std::move(checked));
  if (spec.check) {
    OptionIssues more = spec.check(values);
    issues.insert(issues.end(), more.begin(), more.end());
  }
  if (!issues.empty()) return issues;
  if (simulated) values.Erase("device");
  return values;
}

std::variant<OptionValues, OptionIssues> ValidateFrameOptions(const FrameSourceSpec& spec, const OptionInputs& inputs) {
  auto checked = ValidateOptions(spec.options, inputs, "frame source '" + spec.name + "'");
  if (std::holds_alternative<OptionIssues>(checked) || !spec.check) return checked;
  OptionIssues issues = spec.check(std::get<OptionValues>(checked));
  if (!issues.empty()) return issues;
  return checked;
}

bool KnowsTruePose(const PtzDriverSpec& spec, const OptionValues& options) {
  return spec.true_pose != nullptr || (!spec.simulation.empty() && options.Has(sim::kSimulateKey));
}

std::optional<std::string> CheckPairing(const PtzDriverSpec& ptz, const OptionValues& ptz_options,
                                        const FrameSourceSpec& frames) {
  if (frames.needs_true_pose && !KnowsTruePose(ptz, ptz_options))
    return "'" + frames.name + "' renders where the head really points, which only the mock head or a simulated " +
           "camera knows: driver '" + ptz.name + "' needs a real frame source (e.g. source = \"v4l2\")" +
           (ptz.simulation.empty() ? std::string() : ", or ptz.simulate = \"" + ptz.simulation + "\"");
  return std::nullopt;
}

PtzBackend::PtzBackend() = default;
PtzBackend::~PtzBackend() {
  driver.reset();  // before the simulated camera it talks to
}
PtzBackend::PtzBackend(PtzBackend&&) noexcept = default;
PtzBackend& PtzBackend::operator=(PtzBackend&&) noexcept = default;

Result<PtzBackend> MakePtzBackend(const PtzDriverSpec& spec, const OptionValues& options, const DriverContext& context) {
  PtzBackend backend;
  OptionValues o = options;
  if (!spec.simulation.empty() && o.Has(sim::kSimulateKey)) {
    auto s = sim::StartSimulation(o.String(sim::kSimulateKey), o);
    if (!s) return std::unexpected(s.error());
    o.Set("device", s->device_path);
    backend.simulated = std::move(s->device);
    backend.true_pose = std::move(s->true_pose);
  }
  if (!spec.make) return MakeError(Errc::kNotSupported, "driver '" + spec.name + "' has no maker");
  auto made = spec.make(o, context);
  if (!made) return std::unexpected(made.error());
  backend.driver = std::move(*made);
  if (spec.true_pose) backend.true_pose = spec.true_pose(*backend.driver);
  return backend;
}

Result<std::unique_ptr<FrameSource>> MakeFrameSource(const FrameSourceSpec& spec, const OptionValues& options,
                                                     const DriverContext& context, TruePoseFn true_pose) {
  if (!spec.make) return MakeError(Errc::kNotSupported, "frame source '" + spec.name + "' has no maker");
  return spec.make(options, context, std::move(true_pose));
}

std::string FormatOptionsMarkdown(const std::vector<OptionSpec>& options) {
  std::string s = "| key | value | default | meaning |\n|---|---|---|---|\n";
  for (const auto& o : options) {
    std::string def = FormatDefault(o);
    if (def.empty()) def = o.required ? "(required)" : "";
    s += "| `" + o.key + "` | " + DescribeValue(o) + " | " + (def.empty() || def[0] == '(' ? def : "`" + def + "`") +
         " | " + o.doc + " |\n";
  }
  return s;
}

std::string FormatOptionsHelp(const std::vector<OptionSpec>& options) {
  std::string s;
  for (const auto& o : options) {
    // Built with append(): GCC 12 warns falsely (-Wrestrict, PR 105329) on chained operator+.
    std::string line = "    --";
    line.append(FlagFromKey(o.key));
    if (o.type != OptionType::kBoolean)
      line.append(o.type == OptionType::kString    ? " S"
                  : o.type == OptionType::kInteger ? " N"
                  : o.type == OptionType::kNumber  ? " X"
                                                   : " MIN,MAX");
    if (line.size() < 30) line.resize(30, ' ');
    else line += "  ";
    line += DescribeValue(o);
    if (o.default_value) line += ", default " + FormatDefault(o);
    else if (o.required) line += ", required";
    line += ": " + o.doc + "\n";
    s += line;
  }
  return s;
}

}  // namespace ptzcal::drivers
