# Tests of the Aravis capture backend (device/capture/aravis).
#   depthcue_capture_aravis_unit_tests      frame ids, clocks, config, pixel formats (no network; the
#                                           pairing shared with V4L2 is tested in tests/capture)
#   depthcue_capture_aravis_loopback_tests  the real GVCP/GVSP protocol over loopback with Aravis's
#                                           fake GigE Vision camera, in a network namespace of its own
#   depthcue_capture_aravis_source_tests    the "aravis" FrameSource of the device service
#   depthcue_capture_aravis_service_tests   the device service with --source aravis:... and the host SDK
if(NOT TARGET depthcue_capture_aravis)
  message(STATUS "depthcue: skipping tests/capture/aravis: no Aravis capture backend in this build")
  return()
endif()
if(NOT TARGET depthcue_sdk_cv)
  message(STATUS "depthcue: skipping tests/capture/aravis: they read the Middlebury PNGs through OpenCV")
  return()
endif()
set(aravis_src ${PROJECT_SOURCE_DIR}/device/capture/aravis/src)

depthcue_add_gtest(depthcue_capture_aravis_unit_tests
  SOURCES test_frame_timing.cpp test_config.cpp test_pixel_convert.cpp
  LIBS depthcue_capture_aravis depthcue_sdk_cv
  LABELS aravis)
if(TARGET depthcue_capture_aravis_unit_tests)
  target_include_directories(depthcue_capture_aravis_unit_tests PRIVATE ${aravis_src})
endif()

# A client that takes a camera's control privilege and exits without giving it back.
add_executable(depthcue_aravis_privilege_holder privilege_holder.cpp)
target_link_libraries(depthcue_aravis_privilege_holder PRIVATE PkgConfig::ARAVIS depthcue_warnings)

find_program(DEPTHCUE_ARV_FAKE_GV_CAMERA arv-fake-gv-camera-0.8)
depthcue_add_gtest(depthcue_capture_aravis_loopback_tests
  SOURCES loopback_env.cpp fake_camera.cpp test_loopback_stream.cpp test_loopback_pair.cpp
          test_loopback_recovery.cpp
  LIBS depthcue_capture_aravis depthcue_sdk_cv PkgConfig::ARAVIS depthcue_loopback_namespace
  LABELS aravis loopback)
if(TARGET depthcue_capture_aravis_loopback_tests)
  target_include_directories(depthcue_capture_aravis_loopback_tests PRIVATE ${aravis_src})
  add_dependencies(depthcue_capture_aravis_loopback_tests depthcue_aravis_privilege_holder)
  target_compile_definitions(depthcue_capture_aravis_loopback_tests PRIVATE
    DEPTHCUE_PRIVILEGE_HOLDER="$<TARGET_FILE:depthcue_aravis_privilege_holder>"
    DEPTHCUE_ARV_FAKE_GV_CAMERA="${DEPTHCUE_ARV_FAKE_GV_CAMERA}")
endif()

if(TARGET depthcue_aravis_frame_source)
  depthcue_add_gtest(depthcue_capture_aravis_source_tests
    SOURCES loopback_env.cpp fake_camera.cpp test_frame_source.cpp
    LIBS depthcue_frame_sources depthcue_capture_aravis depthcue_sdk_cv PkgConfig::ARAVIS depthcue_loopback_namespace
    LABELS aravis loopback)
  if(TARGET depthcue_capture_aravis_source_tests)
    target_include_directories(depthcue_capture_aravis_source_tests PRIVATE ${aravis_src})
  endif()
endif()

# depthcued's service with --source aravis:... and the host SDK as its client.
if(TARGET depthcue_aravis_frame_source AND TARGET depthcue_device AND TARGET depthcue_host)
  depthcue_add_gtest(depthcue_capture_aravis_service_tests
    SOURCES loopback_env.cpp fake_camera.cpp test_service_e2e.cpp
    LIBS depthcue_device depthcue_frame_sources depthcue_host depthcue_capture_aravis depthcue_sdk_cv
         PkgConfig::ARAVIS depthcue_loopback_namespace
    LABELS aravis loopback)
  if(TARGET depthcue_capture_aravis_service_tests)
    target_include_directories(depthcue_capture_aravis_service_tests PRIVATE ${aravis_src})
  endif()
endif()
