// The SolveFn ptzcald uses in production: the image front end and the one self-calibration
// pipeline (calib/imagecal, calib/selfcal: closed forms, then the rotating-camera bundle with the
// head's reported angles as priors), from a job's frames to one zoom setting's calibration. The
// pieces are public so that a test can check that `ptzcal selfcal IMAGE...` given the same
// frames, angles and options gives the same numbers.
#pragma once

#include <expected>
#include <string>
#include <vector>

#include "calib/imagecal/image_selfcal.h"
#include "daemon/ptzcald/recalibration_job.h"

namespace ptzcal::daemon {

// The pipeline options a recalibration plan asks for (distortion model, angle prior sigma,
// encoder scale unless a head record corrects the angles, principal point prior sigma).
calib::ImageSelfCalOptions FrameSolverOptions(const ZoomSolveInput& input, const RecalibrationSection& plan);
// The job's frames as the pipeline's input: ids pose0, pose1, ...; one zoom group.
std::vector<calib::ImageFrame> FrameSolverFrames(const ZoomSolveInput& input);
// The committed form of a result; an error for a failed, unconverged or unobservable one.
Result<ZoomCalibration> ZoomCalibrationFromResult(const ZoomSolveInput& input, const calib::ImageSelfCalResult& result);

SolveFn MakeFrameSolver();

}  // namespace ptzcal::daemon
