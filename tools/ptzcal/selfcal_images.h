// The image path of `ptzcal selfcal IMAGE... [--angles FILE]`: self-calibration from the frames
// themselves (calib/imagecal, which hands its matches to the same calib/selfcal pipeline as
// `--matches`), written in the result schema of the matches path (docs/output-formats.md).
// cmd_selfcal.cpp dispatches here when positional images are given. The helpers below are shared
// by both paths so that options, exports and exit codes mean the same in each.
#pragma once

#include <span>
#include <string>
#include <vector>

#include "calib/core/camera_model.h"
#include "calib/io/results_file.h"
#include "calib/selfcal/selfcal.h"
#include "tools/ptzcal/command.h"

namespace ptzcal::tools {

// args: everything after `selfcal`. Returns an exit code of tools/ptzcal/command.h.
int RunSelfcalImages(std::span<const std::string> args);

// --principal-point-sigma-px S and --free-principal-point into `options`; a usage message on error.
std::optional<std::string> ParsePrincipalPointOptions(const ArgParser& ap, calib::selfcal::Options* options);

// The opencv-yaml / ros-camera-info text of one frame of a result (selfcal::ExportFrame: refused
// for failed, unconverged or unobservable results, with the reason on stderr), or nullopt.
std::optional<std::string> ExportText(const calib::io::ProblemResult& result, const std::string& frame_id,
                                      const std::string& camera_name, const calib::ImageSize& size,
                                      const std::string& format);

// Writes `text` to --output (atomically) or stdout; kExitOk or kExitFailure.
int WriteOutput(const ArgParser& ap, const std::string& text);

// Exit status of a result: 0 when it solved and converged, 1 otherwise (the reason on stderr).
int ReportStatus(const calib::io::ProblemResult& result, bool quiet);

}  // namespace ptzcal::tools
