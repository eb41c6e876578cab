# ptzcal: PTZ camera drivers, online self-calibration library, and the ptzcald daemon.
cmake_minimum_required(VERSION 3.25)
project(ptzcal VERSION 0.1.0 LANGUAGES C CXX
        DESCRIPTION "PTZ camera drivers, online self-calibration and the ptzcald daemon")

set(CMAKE_CXX_STANDARD 23)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(PTZCAL_BUILD_TESTS "Build the unit and integration tests" ON)
option(PTZCAL_BUILD_BENCH "Build the benchmarks and accuracy harnesses" ON)
option(PTZCAL_WERROR "Treat compiler warnings as errors (CI)" OFF)
# Each layer includes through its own include root, so that an include across the layering fails
# to compile (cmake/PtzcalHelpers.cmake). CI turns it on (scripts/run-tests); off, every target
# includes from the project root, which compiles the same objects with the same command lines as
# a tree without layer roots and so reuses a compiler cache built from one.
option(PTZCAL_LAYER_INCLUDES "Per-layer include roots that enforce the layering" OFF)
option(PTZCAL_BUILD_MANPAGES "Build the manual pages (needs scdoc)" ON)
# Test binaries share one precompiled header of GoogleTest, GoogleMock, Eigen and the standard
# library (tests/pch): about a third of a cold build's CPU time.
option(PTZCAL_PCH "Precompiled header for the test binaries" ON)
option(PTZCAL_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)

if(PTZCAL_SANITIZE)
  # Debian's libceres.a carries Eigen code compiled without ASan, which takes plain malloc() as
  # 16-byte aligned; Eigen compiled with ASan does not and uses its own aligned allocator. An Eigen
  # object allocated on one side and freed on the other is then reported as a heap overflow. Make
  # every translation unit agree with the library.
  add_compile_definitions(EIGEN_MALLOC_ALREADY_ALIGNED=1)
endif()

list(APPEND CMAKE_MODULE_PATH ${CMAKE_CURRENT_SOURCE_DIR}/cmake)
include(GNUInstallDirs)
# What an install() without COMPONENT belongs to: the runtime package (docs/packaging.md).
set(CMAKE_INSTALL_DEFAULT_COMPONENT_NAME runtime)
include(PtzcalHelpers)

find_package(Threads REQUIRED)
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(Ceres 2.1 REQUIRED)
find_package(OpenCV 4.6 REQUIRED COMPONENTS core imgproc imgcodecs features2d calib3d flann video stitching)
find_package(JPEG REQUIRED)
find_package(nlohmann_json 3.10 REQUIRED)
find_package(tomlplusplus REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(SYSTEMD REQUIRED IMPORTED_TARGET libsystemd)
# IP cameras: the onvif driver (libcurl, pugixml, OpenSSL) and the simulated ONVIF camera's HTTP
# server (libmicrohttpd).
find_package(CURL REQUIRED)
find_package(pugixml REQUIRED)
find_package(OpenSSL REQUIRED COMPONENTS Crypto)
pkg_check_modules(MICROHTTPD REQUIRED IMPORTED_TARGET libmicrohttpd)
if(PTZCAL_BUILD_TESTS)
  find_package(GTest REQUIRED)
  enable_testing()
endif()
if(PTZCAL_BUILD_BENCH)
  find_package(benchmark REQUIRED)
endif()

# The release, for the programs' --version (a header of its own, so that a version bump rebuilds
# only the three main.cpp files).
configure_file(cmake/ptzcal_version.h.in ${PROJECT_BINARY_DIR}/generated/ptzcal_version.h @ONLY)
add_library(ptzcal_version INTERFACE)
target_include_directories(ptzcal_version INTERFACE ${PROJECT_BINARY_DIR}/generated)

# Headers are included by their path from the project root (#include "calib/core/camera_model.h"),
# each layer through an include root of its own, so that the include paths enforce the layering:
# calib (math) sees only calib/, drivers see drivers/ and calib/, the daemon sees daemon/, drivers/
# and calib/ but not tools/ (cmake/PtzcalHelpers.cmake, ptzcal_layer_include_dir).
ptzcal_add_subdirectories(base)
ptzcal_add_subdirectories(calib)
ptzcal_add_subdirectories(drivers)
ptzcal_add_subdirectories(daemon)
ptzcal_add_subdirectories(tools)
add_subdirectory(systemd)
add_subdirectory(docs/man)
add_subdirectory(completions)
include(PtzcalPackage)
include(PtzcalCPack)
if(PTZCAL_BUILD_TESTS)
  ptzcal_add_subdirectories(tests)
endif()
if(PTZCAL_BUILD_BENCH)
  ptzcal_add_subdirectories(bench)
endif()
