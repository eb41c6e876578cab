// What a FeaturesHandle (vision.h) holds: the calib front end's features of one frame. Seen only by
// the vision module's own sources (vision_module.cpp, frame_solver.cpp), which link OpenCV; the
// rest of ptzcald passes the handle around without looking inside.
#pragma once

#include "calib/vision/features.h"
#include "daemon/ptzcald/vision.h"

namespace ptzcal::daemon {

struct VisionFeatures {
  calib::vision::Features features;
};

}  // namespace ptzcal::daemon
