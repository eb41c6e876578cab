# The installed package: ptzcal::calib and ptzcal::drivers (static archives folded from the
# module libraries of calib/ and drivers/), their public headers under include/ptzcal/, the CMake
# package (ptzcalConfig.cmake, its version file, the exported targets) and ptzcal.pc.
# docs/packaging.md says why the archives are static and how a consumer builds against them.

include(CMakePackageConfigHelpers)

set(PTZCAL_INSTALL_INCLUDEDIR ${CMAKE_INSTALL_INCLUDEDIR}/ptzcal)
set(PTZCAL_INSTALL_CMAKEDIR ${CMAKE_INSTALL_LIBDIR}/cmake/ptzcal)

# Every external library a module links, minus the project's own targets; RESULT gets the list.
function(ptzcal_external_deps result)
  set(modules ${ARGN})
  set(deps "")
  foreach(m IN LISTS modules)
    get_target_property(type ${m} TYPE)
    if(type STREQUAL "INTERFACE_LIBRARY")
      get_target_property(libs ${m} INTERFACE_LINK_LIBRARIES)
    else()
      get_target_property(libs ${m} LINK_LIBRARIES)
    endif()
    foreach(l IN LISTS libs)
      if(l AND NOT l MATCHES "^ptzcal_" AND NOT l MATCHES "^\\$<LINK_ONLY:ptzcal_")
        list(APPEND deps ${l})
      endif()
    endforeach()
  endforeach()
  list(REMOVE_DUPLICATES deps)
  set(${result} ${deps} PARENT_SCOPE)
endfunction()

# ptzcal_add_installed_library(LAYER [DEPS ...]): ptzcal_<LAYER> (exported as ptzcal::<LAYER>),
# the objects of every module library of that layer in one archive, and their public headers.
# The module libraries stay what the project's own targets link; only the archive is installed,
# so that a consumer links one name per layer and the .pc file needs no link order of modules.
function(ptzcal_add_installed_library layer)
  cmake_parse_arguments(ARG "" "" "DEPS;EXTRA_HEADERS" ${ARGN})
  get_property(modules GLOBAL PROPERTY PTZCAL_INSTALL_MODULES_${layer})
  set(objects "")
  set(headers ${ARG_EXTRA_HEADERS})
  foreach(m IN LISTS modules)
    get_target_property(type ${m} TYPE)
    if(NOT type STREQUAL "INTERFACE_LIBRARY")
      list(APPEND objects $<TARGET_OBJECTS:${m}>)
    endif()
    get_target_property(h ${m} PTZCAL_PUBLIC_HEADERS)
    if(h)
      list(APPEND headers ${h})
    endif()
  endforeach()
  ptzcal_external_deps(deps ${modules})
  add_library(ptzcal_${layer} STATIC ${objects})
  add_library(ptzcal::${layer} ALIAS ptzcal_${layer})
  set_target_properties(ptzcal_${layer} PROPERTIES EXPORT_NAME ${layer} LINKER_LANGUAGE CXX
                        POSITION_INDEPENDENT_CODE ON)
  target_compile_features(ptzcal_${layer} PUBLIC cxx_std_23)
  ptzcal_layer_include_dir(${layer} build_dir)
  target_include_directories(ptzcal_${layer} PUBLIC $<BUILD_INTERFACE:${build_dir}>
                             $<INSTALL_INTERFACE:${PTZCAL_INSTALL_INCLUDEDIR}>)
  target_link_libraries(ptzcal_${layer} PUBLIC ${ARG_DEPS} ${deps})
  list(REMOVE_DUPLICATES headers)
  get_property(private_headers GLOBAL PROPERTY PTZCAL_PRIVATE_HEADERS)
  if(private_headers)
    list(REMOVE_ITEM headers ${private_headers})
  endif()
  foreach(h IN LISTS headers)
    file(RELATIVE_PATH rel ${PROJECT_SOURCE_DIR} ${h})
    get_filename_component(dir ${rel} DIRECTORY)
    install(FILES ${h} DESTINATION ${PTZCAL_INSTALL_INCLUDEDIR}/${dir} COMPONENT dev)
  endforeach()
  install(TARGETS ptzcal_${layer} EXPORT ptzcalTargets
          ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR} COMPONENT dev)
  set_property(GLOBAL APPEND PROPERTY PTZCAL_INSTALLED_DEPS ${deps})
  set(PTZCAL_${layer}_MODULES ${modules} PARENT_SCOPE)
endfunction()

# base/ (logging under everything), when the tree has it, is an archive of its own that the
# others link; ptzcal.pc names it last.
set(PTZCAL_BASE_DEP "")
set(PTZCAL_PC_BASE_LIB "")
get_property(PTZCAL_BASE_MODULES GLOBAL PROPERTY PTZCAL_INSTALL_MODULES_base)
if(PTZCAL_BASE_MODULES)
  ptzcal_add_installed_library(base)
  set(PTZCAL_BASE_DEP ptzcal_base)
  set(PTZCAL_PC_BASE_LIB " -lptzcal_base")
endif()
ptzcal_add_installed_library(calib DEPS ${PTZCAL_BASE_DEP})
# The driver interfaces (ptz_driver.h, frame_source.h) sit at the top of drivers/.
file(GLOB PTZCAL_DRIVER_INTERFACE_HEADERS ${PROJECT_SOURCE_DIR}/drivers/*.h)
ptzcal_add_installed_library(drivers DEPS ptzcal_calib ${PTZCAL_BASE_DEP}
                             EXTRA_HEADERS ${PTZCAL_DRIVER_INTERFACE_HEADERS})

# The OpenCV modules the archives link, for find_dependency(OpenCV COMPONENTS ...).
get_property(PTZCAL_INSTALLED_DEPS GLOBAL PROPERTY PTZCAL_INSTALLED_DEPS)
set(PTZCAL_OPENCV_COMPONENTS "")
foreach(d IN LISTS PTZCAL_INSTALLED_DEPS)
  if(d MATCHES "^opencv_(.+)$")
    list(APPEND PTZCAL_OPENCV_COMPONENTS ${CMAKE_MATCH_1})
  endif()
endforeach()
list(REMOVE_DUPLICATES PTZCAL_OPENCV_COMPONENTS)
list(JOIN PTZCAL_OPENCV_COMPONENTS " " PTZCAL_OPENCV_COMPONENTS)

install(EXPORT ptzcalTargets NAMESPACE ptzcal:: DESTINATION ${PTZCAL_INSTALL_CMAKEDIR}
        FILE ptzcalTargets.cmake COMPONENT dev)
configure_package_config_file(${PROJECT_SOURCE_DIR}/cmake/ptzcalConfig.cmake.in
                              ${PROJECT_BINARY_DIR}/ptzcalConfig.cmake
                              INSTALL_DESTINATION ${PTZCAL_INSTALL_CMAKEDIR})
# 0.x: a minor release may change the API, so only the same major.minor is compatible.
write_basic_package_version_file(${PROJECT_BINARY_DIR}/ptzcalConfigVersion.cmake
                                 VERSION ${PROJECT_VERSION} COMPATIBILITY SameMinorVersion)
install(FILES ${PROJECT_BINARY_DIR}/ptzcalConfig.cmake ${PROJECT_BINARY_DIR}/ptzcalConfigVersion.cmake
        DESTINATION ${PTZCAL_INSTALL_CMAKEDIR} COMPONENT dev)

# pkg-config. prefix is found from the .pc file's own place, so that `cmake --install --prefix P`
# and DESTDIR staging give a file that is right where it lands.
file(RELATIVE_PATH PTZCAL_PC_TO_PREFIX /${CMAKE_INSTALL_LIBDIR}/pkgconfig /)
string(REGEX REPLACE "/$" "" PTZCAL_PC_TO_PREFIX "${PTZCAL_PC_TO_PREFIX}")
configure_file(${PROJECT_SOURCE_DIR}/cmake/ptzcal.pc.in ${PROJECT_BINARY_DIR}/ptzcal.pc @ONLY)
install(FILES ${PROJECT_BINARY_DIR}/ptzcal.pc DESTINATION ${CMAKE_INSTALL_LIBDIR}/pkgconfig
        COMPONENT dev)
