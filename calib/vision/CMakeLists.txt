# The image front end (issue 4): synthetic frame renderer, features and matching, robust
# homographies (OpenCV USAC MAGSAC++ and Hartley's LMedS with quadrant sampling), line features.
set(PTZCAL_VISION_SRCS
  undistort.cpp
  frame_renderer.cpp
  procedural_sky.cpp
  features.cpp
  homography_fit.cpp
  robust_homography.cpp
  line_features.cpp)
# calib/geometry (sorted before vision) provides the DLT (homography_fit.h).
ptzcal_add_library(ptzcal_calib_vision
  SRCS ${PTZCAL_VISION_SRCS}
  DEPS ptzcal_calib_core ptzcal_calib_geometry opencv_core opencv_imgproc opencv_imgcodecs
       opencv_features2d opencv_calib3d opencv_video)
