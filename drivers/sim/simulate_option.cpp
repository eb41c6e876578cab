#include "drivers/sim/simulate_option.h"

#include <algorithm>

#include "drivers/sim/sim_pelco_d.h"
#include "drivers/sim/sim_visca.h"
#include "drivers/visca/visca_models.h"

namespace ptzcal::drivers::sim {

OptionSpec SimulateOption(const std::string& protocol) {
  return OptionalString(kSimulateKey, "drive the built-in simulated " + protocol + " camera on a pty (instead of device)",
                        {protocol});
}

OptionInputs SimulationDefaults(std::string_view protocol) {
  OptionInputs d;
  if (protocol == "pelco-d") d["model"] = OptionInput{OptionValue(std::string("sim-dome"))};
  return d;
}

Result<Simulation> StartSimulation(std::string_view protocol, const OptionValues& o) {
  Simulation s;
  if (protocol == "visca") {
    SimViscaOptions v;
    v.address = static_cast<int>(o.Integer("address", 1));
    if (auto m = visca::FindViscaModel(o.String("model", "evi-d70"))) v.model = *m;
    const double zoom_tele = std::max(1.0, static_cast<double>(v.model.zoom_tele));
    auto cam = std::make_unique<SimViscaCamera>(v);
    if (auto r = cam->Start(); !r) return std::unexpected(r.error());
    SimViscaCamera* c = cam.get();
    s.true_pose = [c, zoom_tele] { return TruePose{c->pan_deg(), c->tilt_deg(), c->zoom_raw() / zoom_tele}; };
    s.device_path = cam->device_path();
    s.device = std::move(cam);
    return s;
  }
  if (protocol == "pelco-d") {
    SimPelcoDOptions p;
    p.address = static_cast<uint8_t>(o.Integer("address", 1));
    const double zoom_max = p.zoom.max;
    auto dome = std::make_unique<SimPelcoDDome>(p);
    if (auto r = dome->Start(); !r) return std::unexpected(r.error());
    SimPelcoDDome* d = dome.get();
    s.true_pose = [d, zoom_max] { return TruePose{d->pan_deg(), d->tilt_deg(), d->zoom_raw() / zoom_max}; };
    s.device_path = dome->device_path();
    s.device = std::move(dome);
    return s;
  }
  return MakeError(Errc::kInvalidArgument, "no simulated camera speaks '" + std::string(protocol) + "'");
}

}  // namespace ptzcal::drivers::sim
