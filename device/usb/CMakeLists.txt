# device/usb: the device side of the USB transport (docs/USB.md).
#   depthcue_usb_device  the FunctionFS function (descriptors, sessions as
#                        ByteStreams, Linux AIO); needs linux/usb/functionfs.h and
#                        depthcue_protocol (for the ByteStream interface). The wire
#                        contract it shares with host/usb is sdk/usb (depthcue_usb_wire).
# depthcue-usb-gadget.sh (configfs set-up of the gadget) is installed beside depthcued.
# device/service links it where it is built (depthcued --listen usb).
include(CheckIncludeFileCXX)
check_include_file_cxx(linux/usb/functionfs.h DEPTHCUE_HAVE_FUNCTIONFS_H)
check_include_file_cxx(linux/aio_abi.h DEPTHCUE_HAVE_AIO_ABI_H)
if(NOT DEPTHCUE_HAVE_FUNCTIONFS_H OR NOT DEPTHCUE_HAVE_AIO_ABI_H)
  message(STATUS "depthcue: skipping device/usb (no linux/usb/functionfs.h or linux/aio_abi.h: not Linux?)")
  return()
endif()
if(NOT TARGET depthcue_protocol)
  message(STATUS "depthcue: skipping device/usb (no depthcue_protocol)")
  return()
endif()
add_library(depthcue_usb_device STATIC
  src/configfs.cpp
  src/ffs_descriptors.cpp
  src/gadget_listener.cpp
  src/linux_aio.cpp)
target_include_directories(depthcue_usb_device PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(depthcue_usb_device
  PUBLIC depthcue_usb_wire depthcue_protocol depthcue_sdk Threads::Threads
  PRIVATE depthcue_warnings depthcue_opt)
add_library(depthcue::usb_device ALIAS depthcue_usb_device)
# The installed copy carries the project version (its --version).
configure_file(depthcue-usb-gadget.sh ${CMAKE_CURRENT_BINARY_DIR}/depthcue-usb-gadget.sh @ONLY)
install(PROGRAMS ${CMAKE_CURRENT_BINARY_DIR}/depthcue-usb-gadget.sh DESTINATION ${CMAKE_INSTALL_BINDIR} COMPONENT device)
