# depthcue_web: the set-up page of depthcued (docs/SETUP_PAGE.md). An HTTP server
# (cpp-httplib, Debian's libcpp-httplib-dev) that works through the host SDK, as a
# client of the service on a loopback control connection: the page is embedded in
# the binary at configure time (page/index.html becomes a C++ string), so an
# installed depthcued needs no share folder and always serves its own page.
# It links depthcue_host_static (host/, configured after device/: a target named
# here resolves when the build is generated): depthcued carries its own copy of the
# SDK and needs no host library installed.
find_package(PkgConfig QUIET)
if(PkgConfig_FOUND)
  pkg_check_modules(CPP_HTTPLIB IMPORTED_TARGET cpp-httplib)
endif()
if(NOT TARGET PkgConfig::CPP_HTTPLIB OR NOT TARGET depthcue_protocol OR NOT TARGET depthcue_codec
   OR NOT TARGET nlohmann_json::nlohmann_json OR NOT TARGET depthcue_device)
  message(STATUS "depthcue: skipping depthcue_web (the set-up page): needs cpp-httplib "
                 "(libcpp-httplib-dev, see tools/setup.sh), TurboJPEG and the protocol")
  return()
endif()
# The page as a string: re-read whenever page/index.html changes.
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS page/index.html)
file(READ page/index.html DEPTHCUE_INDEX_HTML)
if(DEPTHCUE_INDEX_HTML MATCHES "\\)depthcuepage\"")
  message(FATAL_ERROR "device/web/page/index.html holds the raw string's end )depthcuepage\"")
endif()
configure_file(page/web_page.cpp.in ${CMAKE_CURRENT_BINARY_DIR}/web_page.cpp @ONLY)
add_library(depthcue_web STATIC src/web_server.cpp ${CMAKE_CURRENT_BINARY_DIR}/web_page.cpp)
target_include_directories(depthcue_web PUBLIC include)
target_link_libraries(depthcue_web PUBLIC depthcue_sdk
                                   PRIVATE depthcue_host_static depthcue_protocol depthcue_codec PkgConfig::CPP_HTTPLIB depthcue_device
                                           nlohmann_json::nlohmann_json spdlog::spdlog depthcue_warnings)
# The calibration wizard's calibrator (depthcue_calib, OpenCV): without it the
# wizard's routes say the build has none.
if(TARGET depthcue_calib)
  target_link_libraries(depthcue_web PRIVATE depthcue_calib)
  target_compile_definitions(depthcue_web PRIVATE DEPTHCUE_WEB_WITH_CALIB=1)
endif()
