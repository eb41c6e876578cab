// The image path of `ptzcal selfcal IMAGE... [--angles FILE]` (issue 4, item 5): self-calibration
// from the frames themselves (calib/imagecal), written in the result schema of the matches path
// (docs/output-formats.md). cmd_selfcal.cpp dispatches here when positional images are given.
#pragma once

#include <span>
#include <string>

namespace ptzcal::tools {

// args: everything after `selfcal`. Returns an exit code of tools/ptzcal/command.h.
int RunSelfcalImages(std::span<const std::string> args);

}  // namespace ptzcal::tools
