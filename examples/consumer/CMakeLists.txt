# A program outside the ptzcal tree that builds against the INSTALLED library, the way a user's
# project would. Two ways, selected with -DPTZCAL_CONSUMER_USE_PKGCONFIG:
#   OFF (default): find_package(ptzcal) and the imported targets ptzcal::calib, ptzcal::drivers;
#   ON:            pkg-config's ptzcal.pc.
# With the package installed under a prefix P (or staged there):
#   cmake -S examples/consumer -B /tmp/consumer -DCMAKE_PREFIX_PATH=P && cmake --build /tmp/consumer
#   PKG_CONFIG_PATH=P/lib/pkgconfig cmake -S examples/consumer -B /tmp/consumer-pc -DPTZCAL_CONSUMER_USE_PKGCONFIG=ON
cmake_minimum_required(VERSION 3.25)
project(ptzcal_consumer LANGUAGES CXX)

option(PTZCAL_CONSUMER_USE_PKGCONFIG "Find ptzcal through pkg-config instead of its CMake package" OFF)

add_executable(ptzcal_consumer main.cpp)
# The headers are C++23 (std::expected); the CMake package says so itself, pkg-config cannot.
set_target_properties(ptzcal_consumer PROPERTIES CXX_STANDARD 23 CXX_STANDARD_REQUIRED ON CXX_EXTENSIONS OFF)
if(PTZCAL_CONSUMER_USE_PKGCONFIG)
  find_package(PkgConfig REQUIRED)
  pkg_check_modules(PTZCAL REQUIRED IMPORTED_TARGET ptzcal>=0.1)
  target_link_libraries(ptzcal_consumer PRIVATE PkgConfig::PTZCAL)
else()
  find_package(ptzcal 0.1 REQUIRED COMPONENTS calib drivers)
  target_link_libraries(ptzcal_consumer PRIVATE ptzcal::calib ptzcal::drivers)
endif()
