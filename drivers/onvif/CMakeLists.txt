# ONVIF: the SOAP 1.2 wire format with WS-Security (pugixml, OpenSSL), the HTTP transport
# (libcurl) and the PTZ driver for IP cameras.
ptzcal_add_library(ptzcal_drivers_onvif
  SRCS http_transport.cpp onvif_soap.cpp onvif_driver.cpp onvif_spec.cpp
  DEPS ptzcal_driver_common
  PRIVATE_DEPS CURL::libcurl pugixml::pugixml OpenSSL::Crypto)
