# depthcue_device: the device service as a library (configuration, frame loop,
# stream hub, control server, statistics, Service), shared by the daemon
# depthcued and the tests. Needs the protocol (protobuf) and spdlog.
if(NOT TARGET depthcue_protocol)
  message(STATUS "depthcue: skipping device/service (no depthcue_protocol)")
  return()
endif()
if(NOT TARGET spdlog::spdlog)
  message(STATUS "depthcue: skipping device/service (spdlog not found)")
  return()
endif()
add_library(depthcue_device STATIC
  src/authentication.cpp
  src/calibration_fit.cpp
  src/config_store.cpp
  src/connection_slots.cpp
  src/peer_log.cpp
  src/content_hash.cpp
  src/control_server.cpp
  src/frame_loop.cpp
  src/frame_processor.cpp
  src/service.cpp
  src/statistics.cpp
  src/stream_hub.cpp
  src/systemd_notifier.cpp)
target_include_directories(depthcue_device PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(depthcue_device
  PUBLIC depthcue_protocol depthcue_capture depthcue_backends depthcue_sdk spdlog::spdlog
  PRIVATE depthcue_pipeline_all depthcue_warnings depthcue_opt)
if(TARGET depthcue_codec)
  target_link_libraries(depthcue_device PRIVATE depthcue_codec)
  target_compile_definitions(depthcue_device PRIVATE DEPTHCUE_WITH_CODEC=1)
else()
  message(STATUS "depthcue: depthcued without JPEG (no depthcue_codec): raw streams only")
endif()
if(TARGET depthcue_codec_h264)
  target_link_libraries(depthcue_device PRIVATE depthcue_codec_h264)
  target_compile_definitions(depthcue_device PRIVATE DEPTHCUE_WITH_H264=1)
else()
  message(STATUS "depthcue: depthcued without H.264 (no depthcue_codec_h264)")
endif()
# Every stereo backend this build has (the reference one at least); OpenCV for
# the rectification maps, the CPU remap and the calibration fit check
# (calibration_fit.cpp); the GPU-resident frame path (cuda/camera).
target_link_libraries(depthcue_device PUBLIC depthcue_stereo PRIVATE depthcue_stereo_all)
target_compile_definitions(depthcue_device PRIVATE DEPTHCUE_WITH_STEREO=1)
if(TARGET depthcue_stereo_cv)
  target_link_libraries(depthcue_device PRIVATE depthcue_stereo_cv)
  target_compile_definitions(depthcue_device PRIVATE DEPTHCUE_WITH_STEREO_CV=1)
else()
  message(STATUS "depthcue: depthcued without OpenCV: no rectification of raw cameras")
endif()
if(TARGET depthcue_cuda_camera)
  target_link_libraries(depthcue_device PRIVATE depthcue_cuda_camera)
  target_compile_definitions(depthcue_device PRIVATE DEPTHCUE_WITH_GPU_PATH=1)
endif()
# The service listens on USB (depthcued --listen usb) where device/usb is built;
# without it, a usb listen address is refused with a message saying so.
if(TARGET depthcue_usb_device)
  target_link_libraries(depthcue_device PRIVATE depthcue_usb_device)
  target_compile_definitions(depthcue_device PRIVATE DEPTHCUE_WITH_USB=1)
  message(STATUS "depthcue: depthcued can listen on USB (FunctionFS)")
endif()
# The service manager's notify protocol (Type=notify, the watchdog) through
# libsystemd (Debian's libsystemd-dev); without it depthcued cannot run under the
# Type=notify unit of device/systemd, and says so when NOTIFY_SOCKET is set.
if(PkgConfig_FOUND)
  pkg_check_modules(LIBSYSTEMD QUIET IMPORTED_TARGET libsystemd)
endif()
if(LIBSYSTEMD_FOUND)
  target_link_libraries(depthcue_device PRIVATE PkgConfig::LIBSYSTEMD)
  target_compile_definitions(depthcue_device PRIVATE DEPTHCUE_WITH_SYSTEMD=1)
  set(DEPTHCUE_HAVE_SYSTEMD ON CACHE INTERNAL "libsystemd found (sd_notify, the watchdog)")
else()
  set(DEPTHCUE_HAVE_SYSTEMD OFF CACHE INTERNAL "libsystemd found (sd_notify, the watchdog)")
  message(STATUS "depthcue: depthcued without libsystemd: no Type=notify readiness or watchdog pings")
endif()
add_library(depthcue::device ALIAS depthcue_device)
