# depthcue_usb_wire: the USB transport's wire contract (depthcue/usb/wire.h:
# interface ids, vendor requests, the reply and session-marker formats), header
# only. Both sides link it: the device's FunctionFS function (device/usb) and the
# host's libusb stream (host/usb). docs/USB.md.
add_library(depthcue_usb_wire INTERFACE)
target_include_directories(depthcue_usb_wire INTERFACE ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(depthcue_usb_wire INTERFACE depthcue_sdk)
add_library(depthcue::usb_wire ALIAS depthcue_usb_wire)
