// Registry of the PTZ drivers the `ptzcal ptz` subcommand can open (cmd_ptz.cpp). Each driver
// family registers a maker from any tools/ptzcal/*.cpp file with a static RegisterPtzDriverMaker
// object, so adding a driver touches no shared list (the same pattern as command.h).
//
// A maker declares the extra command-line options it reads ("host", "port", ...) and the value-less
// flags; cmd_ptz.cpp adds them to its ArgParser, parses once, then calls make() of the maker named
// by --driver. The options every serial driver shares (device, baud, address) are parsed by
// cmd_ptz.cpp too but are listed by the makers that use them; duplicates are merged.
#pragma once

#include <functional>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "drivers/common/driver_error.h"
#include "drivers/ptz_driver.h"
#include "tools/ptzcal/command.h"

namespace ptzcal::tools {

struct PtzDriverMaker {
  std::string name;                  // the value of --driver, e.g. "pelco-d", "uvc"
  std::string summary;               // one line for `ptzcal ptz --help`
  std::vector<std::string> options;  // extra options taking a value (without the leading "--")
  std::vector<std::string> flags;    // extra options without a value
  // Builds the driver from the parsed command line; does not open it (cmd_ptz.cpp calls Open()).
  std::function<drivers::Result<std::unique_ptr<drivers::PtzDriver>>(const ArgParser&)> make;
};

struct RegisterPtzDriverMaker {
  explicit RegisterPtzDriverMaker(PtzDriverMaker maker);
};

// nullptr when no maker has that name.
const PtzDriverMaker* FindPtzDriverMaker(std::string_view name);

// Every registered maker, sorted by name.
std::vector<const PtzDriverMaker*> PtzDriverMakers();

}  // namespace ptzcal::tools
