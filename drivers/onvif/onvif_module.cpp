#include "drivers/onvif/onvif_module_internal.h"

#include <memory>

#include "drivers/onvif/http_transport.h"

extern "C" __attribute__((visibility("default"))) ptzcal::drivers::PtzDriver* ptzcal_onvif_make_driver(
    const ptzcal::drivers::OnvifOptions* options, ptzcal::drivers::Clock* clock) {
  return new ptzcal::drivers::OnvifDriver(std::make_unique<ptzcal::drivers::onvif::CurlHttpTransport>(), *options,
                                          clock);
}
