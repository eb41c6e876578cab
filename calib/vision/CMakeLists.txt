# The image front end: synthetic frame renderer, features and matching, robust homographies
# (OpenCV USAC MAGSAC++ and Hartley's LMedS with quadrant sampling), line features.
#
# The renderer (with the undistortion it uses) is a library of its own: the mock camera needs it
# and nothing else of the front end, so the drivers, and the sanitizer build of their tests, do
# not compile the feature and homography code.
ptzcal_add_library(ptzcal_calib_render
  SRCS undistort.cpp frame_renderer.cpp procedural_sky.cpp
  DEPS ptzcal_calib_core opencv_core opencv_imgproc opencv_imgcodecs)
# The renderer's per-sample loops take square roots of sums of squares, never read errno and never
# unmask floating-point exceptions: without errno to set, sqrt is one instruction, and without
# traps both sides of a select may be computed, so the loops over a row of rays vectorise. Neither
# option changes a result (unlike -ffast-math, nothing is reassociated or approximated).
set_source_files_properties(frame_renderer.cpp procedural_sky.cpp PROPERTIES
  COMPILE_OPTIONS "-fno-math-errno;-fno-trapping-math")
set(PTZCAL_VISION_SRCS
  features.cpp
  homography_fit.cpp
  robust_homography.cpp
  line_features.cpp
  patch_alignment.cpp)
# calib/geometry (sorted before vision) provides the DLT (homography_fit.h).
ptzcal_add_library(ptzcal_calib_vision
  SRCS ${PTZCAL_VISION_SRCS}
  DEPS ptzcal_calib_render ptzcal_calib_core ptzcal_calib_geometry opencv_core opencv_imgproc
       opencv_imgcodecs opencv_features2d opencv_calib3d opencv_video)
