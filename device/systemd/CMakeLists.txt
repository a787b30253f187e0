# device/systemd: how the device side runs as a service (docs/PACKAGING.md):
#   depthcued.service            Type=notify with WatchdogSec, its own user, hardened
#   depthcue-usb-gadget.service  the USB gadget (depthcue-usb-gadget.sh setup/teardown)
#   71-depthcue-device.rules     USB3 Vision cameras for the service's group
#   depthcued.default            /etc/default/depthcued: the service's options
#   debian/                      depthcue-device's maintainer scripts and conffiles
#                                (cmake/Packaging.cmake)
# Installed with the component device. Units and rules go under the prefix's lib/
# (/usr/lib/systemd/system and /usr/lib/udev/rules.d for the packages' prefix /usr,
# where systemd and udev read them); the defaults file under the system's sysconfdir
# (/etc for the prefix /usr, PREFIX/etc otherwise).
if(NOT TARGET depthcued)
  return()
endif()
install(FILES depthcued.service depthcue-usb-gadget.service DESTINATION lib/systemd/system COMPONENT device)
install(FILES 71-depthcue-device.rules DESTINATION lib/udev/rules.d COMPONENT device)
# /etc/default/depthcued: the sysconfdir is chosen when installing, not when
# configuring, so that `cmake --install --prefix P` of a build configured for /usr
# writes P/etc, not this machine's /etc (file(INSTALL) adds DESTDIR itself).
install(CODE "
  if(CMAKE_INSTALL_PREFIX STREQUAL \"/usr\")
    set(depthcue_sysconfdir /etc)
  else()
    set(depthcue_sysconfdir \"\${CMAKE_INSTALL_PREFIX}/etc\")
  endif()
  file(INSTALL DESTINATION \"\${depthcue_sysconfdir}/default\" TYPE FILE RENAME depthcued
       FILES \"${CMAKE_CURRENT_SOURCE_DIR}/depthcued.default\")
" COMPONENT device)
