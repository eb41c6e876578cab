# End-to-end timing and accuracy of self-calibration from images beside OpenCV's stitching
# estimators (harness printing a table).
ptzcal_add_benchmark(calib_imagecal_harness HARNESS
  SRCS imagecal_harness.cpp
  DEPS ptzcal_calib_imagecal opencv_stitching)
# Real image sets from a directory given on the command line (never read by a test).
ptzcal_add_benchmark(calib_imagecal_real_sets HARNESS
  SRCS real_sets.cpp
  DEPS ptzcal_calib_imagecal opencv_imgcodecs opencv_imgproc)
# Whether the image path's reported standard deviations match its errors over many renders.
ptzcal_add_benchmark(calib_imagecal_consistency HARNESS
  SRCS consistency_bench.cpp
  DEPS ptzcal_calib_imagecal)
