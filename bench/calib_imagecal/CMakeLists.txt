# End-to-end timing and accuracy of self-calibration from images beside OpenCV's stitching
# estimators (harness printing a table).
ptzcal_add_benchmark(calib_imagecal_harness HARNESS
  SRCS imagecal_harness.cpp
  DEPS ptzcal_calib_imagecal opencv_stitching)
# Whether the image path's reported standard deviations match its errors over many renders.
ptzcal_add_benchmark(calib_imagecal_consistency HARNESS
  SRCS consistency_bench.cpp
  DEPS ptzcal_calib_imagecal)
