# The `ptzcal selfcal` pipeline: matches problem -> closed form (-> refinement) -> result.
set(PTZCAL_SELFCAL_DEPS ptzcal_calib_core ptzcal_calib_io ptzcal_calib_geometry ptzcal_calib_pantilt
                         ptzcal_calib_synthetic ptzcal_calib_bundle)
set(PTZCAL_SELFCAL_DEFS "")
# Kim-Hong's refinement (pan-tilt-refined) is part of ptzcal_calib_pantilt when its source is built.
get_target_property(PTZCAL_PANTILT_SOURCES ptzcal_calib_pantilt SOURCES)
if(PTZCAL_PANTILT_SOURCES MATCHES "pan_tilt_refine.cpp")
  list(APPEND PTZCAL_SELFCAL_DEFS PTZCAL_SELFCAL_HAVE_PANTILT_REFINE)
endif()
ptzcal_add_library(ptzcal_calib_selfcal
  SRCS selfcal.cpp refine.cpp synthetic_problem.cpp
  DEPS ${PTZCAL_SELFCAL_DEPS})
target_compile_definitions(ptzcal_calib_selfcal PRIVATE ${PTZCAL_SELFCAL_DEFS})
