# The image front end (issue 4): synthetic frame renderer, features and matching, robust
# homographies (OpenCV USAC MAGSAC++ and Hartley's LMedS with quadrant sampling), line features.
set(PTZCAL_VISION_SRCS
  undistort.cpp
  frame_renderer.cpp
  features.cpp
  homography_fit.cpp
  robust_homography.cpp
  line_features.cpp)
set(PTZCAL_VISION_DEPS ptzcal_calib_core opencv_core opencv_imgproc opencv_imgcodecs
    opencv_features2d opencv_calib3d opencv_video)
# calib/geometry (sorted before vision) provides the project's DLT; without it the front end
# uses its own normalised DLT with the same conventions (homography_fit.h).
if(TARGET ptzcal_calib_geometry)
  list(APPEND PTZCAL_VISION_DEPS ptzcal_calib_geometry)
endif()
ptzcal_add_library(ptzcal_calib_vision
  SRCS ${PTZCAL_VISION_SRCS}
  DEPS ${PTZCAL_VISION_DEPS})
if(TARGET ptzcal_calib_geometry)
  target_compile_definitions(ptzcal_calib_vision PRIVATE PTZCAL_VISION_HAVE_GEOMETRY)
endif()
