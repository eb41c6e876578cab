# ONVIF: the SOAP 1.2 wire format with WS-Security (pugixml, OpenSSL), the HTTP transport
# (libcurl) and the PTZ driver for IP cameras, built into the module ptzcal_onvif.so, which the
# driver table's entry (ptzcal_drivers_onvif_spec, light) loads only when driver = "onvif": the
# daemon's start-up does not map libcurl, pugixml or OpenSSL (onvif_module_internal.h).
ptzcal_add_library(ptzcal_drivers_onvif
  SRCS http_transport.cpp onvif_soap.cpp onvif_driver.cpp
  DEPS ptzcal_driver_common
  PRIVATE_DEPS CURL::libcurl pugixml::pugixml OpenSSL::Crypto
  NO_INSTALL)
ptzcal_add_library(ptzcal_drivers_onvif_spec
  SRCS onvif_spec.cpp
  DEPS ptzcal_driver_common ptzcal_base_module_loader)

add_library(ptzcal_onvif_module MODULE onvif_module.cpp)
ptzcal_target_layer_includes(ptzcal_onvif_module PRIVATE)
target_link_libraries(ptzcal_onvif_module PRIVATE ptzcal_drivers_onvif)
ptzcal_target_options(ptzcal_onvif_module)
# Only the entry point is exported; the static code inside stays the module's own.
set_target_properties(ptzcal_onvif_module PROPERTIES
  OUTPUT_NAME ptzcal_onvif PREFIX "" SUFFIX ".so"
  LIBRARY_OUTPUT_DIRECTORY ${PTZCAL_MODULE_BUILD_DIR}
  CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON)
target_link_options(ptzcal_onvif_module PRIVATE -Wl,--exclude-libs,ALL -Wl,--no-undefined)
install(TARGETS ptzcal_onvif_module LIBRARY DESTINATION ${PTZCAL_MODULE_DIR} COMPONENT runtime)
