// The SolveFn ptzcald uses in production: the vision front end (features, robust homographies)
// and the solvers (closed form, then the rotating-camera bundle with the head's reported angles as
// priors) from a job's frames to one zoom setting's calibration.
#pragma once

#include "daemon/ptzcald/recalibration_job.h"

namespace ptzcal::daemon {

SolveFn MakeFrameSolver();

}  // namespace ptzcal::daemon
