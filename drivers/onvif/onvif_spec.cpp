#include "drivers/onvif/onvif_spec.h"

#include <mutex>

#include "base/module_loader.h"
#include "drivers/onvif/onvif_driver.h"
#include "drivers/onvif/onvif_module_internal.h"

namespace ptzcal::drivers {
namespace {

OptionIssues CheckOnvif(const OptionValues& o) {
  OptionIssues issues;
  if (o.Has("password") && o.Has("password_file"))
    issues.push_back({"password_file", "give password or password_file, not both"});
  if (o.Has("pan_range_deg") != o.Has("tilt_range_deg"))
    issues.push_back({o.Has("pan_range_deg") ? "tilt_range_deg" : "pan_range_deg",
                      "pan_range_deg and tilt_range_deg go together"});
  const std::string url = o.String("url");
  if (url.rfind("http://", 0) != 0 && url.rfind("https://", 0) != 0)
    issues.push_back({"url", "must be an http:// or https:// URL, got '" + url + "'"});
  if ((o.Has("password") || o.Has("password_file")) && o.String("username").empty())
    issues.push_back({"username", "a password needs a username"});
  return issues;
}

// The module's maker, loaded once and kept for the life of the process (the drivers it makes run
// its code).
Result<PtzcalOnvifMakeDriver*> OnvifModule() {
  static std::mutex mutex;
  static PtzcalOnvifMakeDriver* make = nullptr;
  std::lock_guard lock(mutex);
  if (make) return make;
  auto path = ptzcal::FindModule(PTZCAL_ONVIF_MODULE_FILE, ptzcal::ModuleSearchDirs(PTZCAL_MODULE_DIR_ENV));
  if (!path) return MakeError(Errc::kNotSupported, "the onvif driver's module: " + path.error());
  auto module = ptzcal::LoadedModule::Open(*path);
  if (!module) return MakeError(Errc::kNotSupported, "the onvif driver's module: " + module.error());
  auto symbol = module->Symbol<PtzcalOnvifMakeDriver>("ptzcal_onvif_make_driver");
  if (!symbol) return MakeError(Errc::kNotSupported, "the onvif driver's module: " + symbol.error());
  module->Leak();
  make = *symbol;
  return make;
}

Result<std::unique_ptr<PtzDriver>> MakeOnvif(const OptionValues& o, const DriverContext& context) {
  OnvifOptions v;
  v.url = o.String("url");
  v.username = o.String("username");
  v.password = o.String("password");
  v.password_file = o.String("password_file");  // read at Open(): a missing file is not a refusal to start
  v.profile = o.String("profile");
  v.timeout_ms = static_cast<int>(o.Integer("timeout_ms"));
  if (auto r = o.Range("pan_range_deg")) v.pan_range_deg = AxisRange{r->min, r->max};
  if (auto r = o.Range("tilt_range_deg")) v.tilt_range_deg = AxisRange{r->min, r->max};
  v.invert_pan = o.Boolean("invert_pan");
  v.invert_tilt = o.Boolean("invert_tilt");
  v.max_pan_speed_dps = o.Number("max_pan_speed_dps");
  v.max_tilt_speed_dps = o.Number("max_tilt_speed_dps");
  auto make = OnvifModule();
  if (!make) return std::unexpected(make.error());
  return std::unique_ptr<PtzDriver>((*make)(&v, context.clock));
}

}  // namespace

const PtzDriverSpec& OnvifDriverSpec() {
  static const PtzDriverSpec spec = [] {
    PtzDriverSpec s;
    s.name = "onvif";
    s.summary = "IP cameras through ONVIF's PTZ service (SOAP over HTTP)";
    s.options = {
        RequiredString("url", "the device service, http://CAMERA/onvif/device_service"),
        StringOption("username", "user for WS-Security (or HTTP digest) authentication; empty: none", ""),
        OptionalString("password", "the user's password (prefer password_file)"),
        OptionalString("password_file", "a file whose first line is the password, readable by the service alone"),
        StringOption("profile", "media profile token; empty: the first profile with a PTZ configuration", ""),
        IntegerOption("timeout_ms", "deadline of each ONVIF request, connection included", 5000, 100, 60000),
        OptionalNumberRange("pan_range_deg", "degrees of pan the generic space spans (unset: the camera's degrees)",
                            -360.0, 360.0),
        OptionalNumberRange("tilt_range_deg", "degrees of tilt the generic space spans (unset: the camera's degrees)",
                            -180.0, 180.0),
        BooleanOption("invert_pan", "the camera's pan grows to the left", false),
        BooleanOption("invert_tilt", "the camera's tilt grows downwards", false),
        NumberOption("max_pan_speed_dps", "pan degrees per second at full speed, so soft limits stop in time; 0: unknown",
                     0.0, 0.0, 1000.0),
        NumberOption("max_tilt_speed_dps", "tilt degrees per second at full speed; 0: unknown", 0.0, 0.0, 1000.0),
    };
    s.check = CheckOnvif;
    s.make = MakeOnvif;
    return s;
  }();
  return spec;
}

}  // namespace ptzcal::drivers
