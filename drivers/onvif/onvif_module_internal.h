// The entry point of the onvif module (ptzcal_onvif.so, loaded with base/module_loader.h only when
// a configuration names driver = "onvif"), so that ptzcald's start-up neither maps nor relocates
// libcurl, pugixml and OpenSSL. The module holds the driver and its transport; the driver table's
// entry (onvif_spec.cpp) holds only the options, and loads the module in its maker.
#pragma once

#include "drivers/common/clock.h"
#include "drivers/onvif/onvif_driver.h"

// The module's file name, and the environment variable that overrides where it is looked for
// (base/module_loader.h, ModuleSearchDirs).
#define PTZCAL_ONVIF_MODULE_FILE "ptzcal_onvif.so"
#define PTZCAL_MODULE_DIR_ENV "PTZCAL_MODULE_DIR"

extern "C" {
// A new driver over libcurl (never null); the caller owns it. The module must stay loaded while
// the driver lives.
using PtzcalOnvifMakeDriver = ptzcal::drivers::PtzDriver*(const ptzcal::drivers::OnvifOptions* options,
                                                          ptzcal::drivers::Clock* clock);
ptzcal::drivers::PtzDriver* ptzcal_onvif_make_driver(const ptzcal::drivers::OnvifOptions* options,
                                                     ptzcal::drivers::Clock* clock);
}
