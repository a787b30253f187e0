# host/usb: the host side of the USB transport (docs/USB.md): usb:// addresses,
# discovery and hotplug of depthcue devices, and a ByteStream over the bulk
# endpoints with asynchronous libusb transfers. Needs libusb-1.0 (linked
# dynamically: Debian's static libusb needs a libudev.a that does not exist).
#   depthcue_usb_uri    usb:// parsing only (no libusb): built everywhere
#   depthcue_usb_host   discovery, hotplug, UsbHostStream
add_library(depthcue_usb_uri STATIC src/host_uri.cpp)
target_include_directories(depthcue_usb_uri PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(depthcue_usb_uri PUBLIC depthcue_sdk PRIVATE depthcue_warnings)

if(NOT DEPTHCUE_HAVE_LIBUSB)
  message(STATUS "depthcue: skipping host/usb's libusb part (libusb-1.0 not found)")
  return()
endif()
if(NOT TARGET depthcue_protocol OR NOT TARGET depthcue_usb_wire)
  message(STATUS "depthcue: skipping host/usb (no depthcue_protocol)")
  return()
endif()
add_library(depthcue_usb_host STATIC
  src/host_monitor.cpp
  src/host_stream.cpp
  src/usb_context.cpp)
target_include_directories(depthcue_usb_host PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(depthcue_usb_host
  PUBLIC depthcue_usb_uri depthcue_usb_wire depthcue_protocol depthcue_sdk Threads::Threads
  PRIVATE PkgConfig::LIBUSB depthcue_warnings depthcue_opt)
add_library(depthcue::usb_host ALIAS depthcue_usb_host)
# The rule is the host's (it lets the host SDK open a camera without root): it goes
# with the host library. udev reads lib/udev/rules.d under the prefix /usr (not
# lib/<multiarch>).
install(FILES 70-depthcue.rules DESTINATION lib/udev/rules.d COMPONENT host)
