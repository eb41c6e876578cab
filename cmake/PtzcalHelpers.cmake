# Helpers shared by every CMakeLists.txt of the project (in the manner of COLMAP's CMakeHelper).

# Adds DIR itself when it has a CMakeLists.txt, then every immediate subdirectory of DIR that has
# one, in sorted order. Lets each area own its folder without editing a shared list.
function(ptzcal_add_subdirectories dir)
  set(abs ${CMAKE_CURRENT_SOURCE_DIR}/${dir})
  if(EXISTS ${abs}/CMakeLists.txt)
    add_subdirectory(${dir})
    return()
  endif()
  file(GLOB children LIST_DIRECTORIES true RELATIVE ${abs} ${abs}/*)
  list(SORT children)
  foreach(child IN LISTS children)
    if(IS_DIRECTORY ${abs}/${child} AND EXISTS ${abs}/${child}/CMakeLists.txt)
      add_subdirectory(${dir}/${child})
    endif()
  endforeach()
endfunction()

# Adds every immediate subdirectory of the current source directory that has a CMakeLists.txt.
function(ptzcal_add_child_directories)
  file(GLOB children LIST_DIRECTORIES true RELATIVE ${CMAKE_CURRENT_SOURCE_DIR} ${CMAKE_CURRENT_SOURCE_DIR}/*)
  list(SORT children)
  foreach(child IN LISTS children)
    if(IS_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}/${child} AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${child}/CMakeLists.txt)
      add_subdirectory(${child})
    endif()
  endforeach()
endfunction()

# Warnings and sanitizer flags applied to every project target.
function(ptzcal_target_options target)
  target_compile_options(${target} PRIVATE -Wall -Wextra -Wpedantic)
  if(PTZCAL_WERROR)
    target_compile_options(${target} PRIVATE -Werror)
  endif()
  if(PTZCAL_SANITIZE)
    target_compile_options(${target} PRIVATE -fsanitize=address,undefined -fno-omit-frame-pointer
                                             -fno-sanitize-recover=undefined)
    target_link_options(${target} PRIVATE -fsanitize=address,undefined)
  endif()
endfunction()

# The layer a source folder belongs to: the first component of its path below the project root
# (base, calib, drivers, daemon, tools), or "all" for tests/ and bench/, which may see every layer.
function(ptzcal_layer_of dir out)
  file(RELATIVE_PATH rel ${PROJECT_SOURCE_DIR} ${dir})
  string(REGEX MATCH "^[^/]+" top "${rel}")
  if(top MATCHES "^(base|calib|drivers|daemon|tools)$")
    set(${out} ${top} PARENT_SCOPE)
  else()
    set(${out} all PARENT_SCOPE)
  endif()
endfunction()

# The include root of a layer. Headers are included by their path from the project root
# ("calib/core/camera_model.h"), but a layer's targets do not get the project root itself: they
# get ${PROJECT_BINARY_DIR}/layers/<layer>, which holds one symlink, <layer> -> the source folder.
# So a target sees its own layer and, through what it links, the layers below it, and nothing
# else: calib cannot include drivers/ or daemon/, the daemon cannot include tools/. tests/ and
# bench/ get the project root.
function(ptzcal_layer_include_dir layer out)
  if(layer STREQUAL "all" OR NOT PTZCAL_LAYER_INCLUDES)
    set(${out} ${PROJECT_SOURCE_DIR} PARENT_SCOPE)
    return()
  endif()
  set(root ${PROJECT_BINARY_DIR}/layers/${layer})
  if(NOT EXISTS ${root}/${layer})
    file(MAKE_DIRECTORY ${root})
    file(CREATE_LINK ${PROJECT_SOURCE_DIR}/${layer} ${root}/${layer} SYMBOLIC)
  endif()
  set(${out} ${root} PARENT_SCOPE)
endfunction()

# Gives TARGET the include root of the layer its CMakeLists.txt lives in (PUBLIC for libraries,
# so that what links them sees the same headers; PRIVATE for executables and tests).
function(ptzcal_target_layer_includes target scope)
  ptzcal_layer_of(${CMAKE_CURRENT_SOURCE_DIR} layer)
  ptzcal_layer_include_dir(${layer} dir)
  if(scope STREQUAL "PRIVATE")
    target_include_directories(${target} PRIVATE ${dir})
  else()
    target_include_directories(${target} ${scope} $<BUILD_INTERFACE:${dir}>)
  endif()
  set_property(TARGET ${target} PROPERTY PTZCAL_LAYER ${layer})
endfunction()

# ptzcal_add_library(NAME SRCS a.cpp b.cpp DEPS lib1 lib2 [PRIVATE_DEPS ...] [NO_INSTALL])
# A static library whose headers are included by their path from the project root, through the
# include root of its layer. Libraries of base/, calib/ and drivers/ are part of the installed
# package (folded into ptzcal::base, ptzcal::calib and ptzcal::drivers by
# ptzcal_add_installed_library, with their headers) unless NO_INSTALL says the library only
# serves tests and benchmarks.
function(ptzcal_add_library name)
  cmake_parse_arguments(ARG "NO_INSTALL" "" "SRCS;DEPS;PRIVATE_DEPS" ${ARGN})
  if(ARG_SRCS)
    add_library(${name} STATIC ${ARG_SRCS})
    ptzcal_target_layer_includes(${name} PUBLIC)
    target_link_libraries(${name} PUBLIC ${ARG_DEPS} PRIVATE ${ARG_PRIVATE_DEPS})
    set_target_properties(${name} PROPERTIES POSITION_INDEPENDENT_CODE ON)
    ptzcal_target_options(${name})
  else()
    add_library(${name} INTERFACE)
    ptzcal_target_layer_includes(${name} INTERFACE)
    target_link_libraries(${name} INTERFACE ${ARG_DEPS})
  endif()
  get_property(layer TARGET ${name} PROPERTY PTZCAL_LAYER)
  if(NOT layer MATCHES "^(base|calib|drivers)$")
    return()
  endif()
  # The headers of a library: those of its folder and of the folders of its sources.
  set(dirs ${CMAKE_CURRENT_SOURCE_DIR})
  foreach(src IN LISTS ARG_SRCS)
    get_filename_component(src_abs ${src} REALPATH BASE_DIR ${CMAKE_CURRENT_SOURCE_DIR})
    get_filename_component(src_dir ${src_abs} DIRECTORY)
    list(APPEND dirs ${src_dir})
  endforeach()
  list(REMOVE_DUPLICATES dirs)
  if(ARG_NO_INSTALL)
    # The headers beside its sources are its own, so private too (hartley_experiment.h).
    foreach(src IN LISTS ARG_SRCS)
      get_filename_component(stem ${src} NAME_WE)
      get_filename_component(src_abs ${src} REALPATH BASE_DIR ${CMAKE_CURRENT_SOURCE_DIR})
      get_filename_component(src_dir ${src_abs} DIRECTORY)
      set_property(GLOBAL APPEND PROPERTY PTZCAL_PRIVATE_HEADERS ${src_dir}/${stem}.h)
    endforeach()
    return()
  endif()
  set_property(GLOBAL APPEND PROPERTY PTZCAL_INSTALL_MODULES_${layer} ${name})
  # The public headers: every header of those folders, except the *_internal.h ones (and those of
  # NO_INSTALL libraries, taken out when the archive is assembled).
  set(headers "")
  foreach(d IN LISTS dirs)
    file(GLOB h ${d}/*.h)
    list(APPEND headers ${h})
  endforeach()
  list(FILTER headers EXCLUDE REGEX "_internal\\.h$")
  set_property(TARGET ${name} PROPERTY PTZCAL_PUBLIC_HEADERS ${headers})
endfunction()

# ptzcal_add_executable(NAME SRCS ... DEPS ...)
function(ptzcal_add_executable name)
  cmake_parse_arguments(ARG "" "" "SRCS;DEPS" ${ARGN})
  add_executable(${name} ${ARG_SRCS})
  ptzcal_target_layer_includes(${name} PRIVATE)
  target_link_libraries(${name} PRIVATE ${ARG_DEPS})
  ptzcal_target_options(${name})
endfunction()

# ptzcal_add_test(NAME SRCS ... DEPS ... [LABELS l1 l2] [TIMEOUT seconds] [NO_MAIN])
# One GoogleTest binary, registered with ctest test by test (gtest_discover_tests), so a failing
# case is named in the ctest output. Labels let slow suites (fault, hil) be selected with -L.
function(ptzcal_add_test name)
  cmake_parse_arguments(ARG "NO_MAIN" "TIMEOUT" "SRCS;DEPS;LABELS" ${ARGN})
  add_executable(${name} ${ARG_SRCS})
  target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR})
  if(ARG_NO_MAIN)
    target_link_libraries(${name} PRIVATE ${ARG_DEPS} GTest::gmock GTest::gtest)
  else()
    target_link_libraries(${name} PRIVATE ${ARG_DEPS} GTest::gmock_main)
  endif()
  target_compile_definitions(${name} PRIVATE
    PTZCAL_TEST_DATA_DIR="${PROJECT_SOURCE_DIR}/tests/data"
    PTZCAL_BINARY_DIR="${PROJECT_BINARY_DIR}")
  ptzcal_target_options(${name})
  if(PTZCAL_PCH AND TARGET ptzcal_test_pch)
    target_link_libraries(${name} PRIVATE Eigen3::Eigen)
    target_precompile_headers(${name} REUSE_FROM ptzcal_test_pch)
  endif()
  if(NOT ARG_TIMEOUT)
    set(ARG_TIMEOUT 120)
  endif()
  if(NOT ARG_LABELS)
    set(ARG_LABELS unit)
  endif()
  # On a fresh clone ctest has no measured costs (Testing/Temporary/CTestCostData.txt) and starts
  # tests in the order they were added, so a minute-long suite may start last and run alone.
  # Slow suites start first; ctest replaces these guesses with measurements after one run.
  set(cost 1)
  if("slow" IN_LIST ARG_LABELS)
    set(cost 100)
  endif()
  include(GoogleTest)
  # Test names are "<binary>.<Suite>.<Case>", so `ctest -R calib_geometry_test` selects a binary.
  gtest_discover_tests(${name}
    TEST_PREFIX "${name}."
    DISCOVERY_TIMEOUT 60
    PROPERTIES TIMEOUT ${ARG_TIMEOUT} LABELS "${ARG_LABELS}" COST ${cost})
endfunction()

# ptzcal_add_benchmark(NAME SRCS ... DEPS ...): a Google Benchmark binary (not run by ctest).
function(ptzcal_add_benchmark name)
  cmake_parse_arguments(ARG "HARNESS" "" "SRCS;DEPS" ${ARGN})
  add_executable(${name} ${ARG_SRCS})
  target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR})
  if(ARG_HARNESS)
    target_link_libraries(${name} PRIVATE ${ARG_DEPS})
  else()
    target_link_libraries(${name} PRIVATE ${ARG_DEPS} benchmark::benchmark)
  endif()
  ptzcal_target_options(${name})
endfunction()

# ptzcal_add_module(NAME SRCS ... DEPS ...): a shared module, loaded with dlopen on first use
# (base/module_loader.h), so that what it links (OpenCV, Ceres) is not mapped at a program's
# start. Built into the build tree's module directory (where tests and benchmarks find it) and
# installed into <libdir>/ptzcal/. Only its entry points are exported: the static archives it
# folds in stay private to it (--exclude-libs), and an unresolved symbol fails the link.
function(ptzcal_add_module name)
  cmake_parse_arguments(ARG "" "" "SRCS;DEPS" ${ARGN})
  add_library(${name} MODULE ${ARG_SRCS})
  ptzcal_target_layer_includes(${name} PRIVATE)
  target_link_libraries(${name} PRIVATE ${ARG_DEPS})
  set_target_properties(${name} PROPERTIES
    PREFIX ""
    LIBRARY_OUTPUT_DIRECTORY ${PTZCAL_MODULE_BUILD_DIR}
    CXX_VISIBILITY_PRESET hidden
    VISIBILITY_INLINES_HIDDEN ON)
  target_link_options(${name} PRIVATE -Wl,--no-undefined -Wl,--exclude-libs,ALL -Wl,--as-needed)
  ptzcal_target_options(${name})
  install(TARGETS ${name} LIBRARY DESTINATION ${PTZCAL_MODULE_DIR})
endfunction()
