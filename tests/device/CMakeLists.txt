# Tests of the device service: configuration store and persistence, stream hub,
# and the whole service over real loopback sockets (in-process), plus the
# depthcued executable itself (spawned).
if(NOT TARGET depthcue_protocol OR NOT TARGET spdlog::spdlog)
  return()
endif()
depthcue_add_gtest(depthcue_device_tests
  SOURCES config_store_test.cpp calibration_test.cpp stream_hub_test.cpp service_test.cpp sources_test.cpp hardening_test.cpp
          connection_slots_test.cpp
  LIBS depthcue_device depthcue_frame_sources
  LABELS device)
# Authenticated control with roles: the service, the SDK and the C ABI together.
depthcue_add_gtest(depthcue_auth_tests
  SOURCES auth_test.cpp
  LIBS depthcue_host depthcue_host_c depthcue_device depthcue_frame_sources
  LABELS device)
depthcue_add_gtest(depthcue_daemon_tests
  SOURCES daemon_test.cpp
  LIBS depthcue_host depthcue_device
  LABELS device)
depthcue_add_gtest(depthcue_frame_loop_tests
  SOURCES frame_loop_test.cpp frame_deadline_test.cpp
  LIBS depthcue_host depthcue_device depthcue_frame_sources depthcue_capture
  LABELS device)
# H.264 streams through the service and the SDK's FrameDecoder.
if(TARGET depthcue_codec_h264)
  depthcue_add_gtest(depthcue_h264_stream_tests
    SOURCES h264_stream_test.cpp
    LIBS depthcue_host depthcue_device depthcue_frame_sources
    LABELS device)
endif()
if(TARGET depthcue_daemon_tests)
  target_compile_definitions(depthcue_daemon_tests PRIVATE DEPTHCUED_PATH="$<TARGET_FILE:depthcued>")
  add_dependencies(depthcue_daemon_tests depthcued)
  # LD_PRELOADed into depthcued to hold its library start (a SIGTERM in the first milliseconds).
  add_library(depthcue_slow_start_preload MODULE slow_start_preload.cpp)
  target_compile_definitions(depthcue_daemon_tests
    PRIVATE SLOW_START_PRELOAD="$<TARGET_FILE:depthcue_slow_start_preload>")
  add_dependencies(depthcue_daemon_tests depthcue_slow_start_preload)
endif()
# Focus mode nearest through the device on the synthetic street with the pushed
# box (needs the simulated sources).
if(TARGET depthcue_sim_sources)
  depthcue_add_gtest(depthcue_nearest_focus_service_tests
    SOURCES nearest_focus_test.cpp
    LIBS depthcue_host depthcue_device depthcue_frame_sources
    LABELS device)
endif()
# The refinement and the temporal filter set over the protocol change what the
# frame loop runs (the reference matcher on the test pattern).
depthcue_add_gtest(depthcue_pipeline_config_service_tests
  SOURCES pipeline_config_test.cpp
  LIBS depthcue_host depthcue_device depthcue_frame_sources
  LABELS device)
# The set-up page (depthcued --web) over real HTTP: python3's urllib against the
# real depthcued, checked with depthcue-ctl (docs/SETUP_PAGE.md).
find_package(Python3 COMPONENTS Interpreter QUIET)
if(TARGET depthcue_web AND TARGET depthcued AND TARGET depthcue-ctl AND Python3_Interpreter_FOUND)
  add_test(NAME web.setup_page
           COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/web_test.py $<TARGET_FILE:depthcued>
                   $<TARGET_FILE:depthcue-ctl>)
  set_tests_properties(web.setup_page PROPERTIES LABELS web TIMEOUT 300)
  # Roles for HTTP peers (log-in with the device's credentials) and the
  # calibration wizard, on a network address (docs/SECURITY.md, docs/FIELD.md).
  add_test(NAME web.roles
           COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/web_roles_test.py $<TARGET_FILE:depthcued>
                   $<TARGET_FILE:depthcue-ctl>)
  set_tests_properties(web.roles PROPERTIES LABELS "web;calib" TIMEOUT 300)
  # The page in a real browser: Debian's headless chromium through chromedriver
  # and python3-selenium (Debian's python3, where selenium is installed); the
  # screenshot it writes is docs/images/setup_page.png.
  find_program(DEPTHCUE_CHROMEDRIVER chromedriver)
  find_program(DEPTHCUE_DEBIAN_PYTHON3 python3 PATHS /usr/bin NO_DEFAULT_PATH)
  if(DEPTHCUE_CHROMEDRIVER AND DEPTHCUE_DEBIAN_PYTHON3)
    execute_process(COMMAND ${DEPTHCUE_DEBIAN_PYTHON3} -c "import selenium" RESULT_VARIABLE no_selenium
                    OUTPUT_QUIET ERROR_QUIET)
    if(no_selenium EQUAL 0)
      add_test(NAME web.browser
               COMMAND ${DEPTHCUE_DEBIAN_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/web_browser_test.py
                       $<TARGET_FILE:depthcued> $<TARGET_FILE:depthcue-ctl> ${DEPTHCUE_CHROMEDRIVER}
                       ${CMAKE_CURRENT_BINARY_DIR}/setup_page.png ${CMAKE_CURRENT_BINARY_DIR}/calibration_wizard.png)
      set_tests_properties(web.browser PROPERTIES LABELS "web;browser" TIMEOUT 300)
    endif()
  endif()
endif()
# The service manager's notify protocol and watchdog (Type=notify, WatchdogSec)
# against a real notify socket: depthcued spawned as systemd starts it, and the
# in-process service with a stalled enhancement.
if(TARGET depthcued)
  depthcue_add_gtest(depthcue_watchdog_tests
    SOURCES watchdog_test.cpp
    LIBS depthcue_device depthcue_frame_sources
    LABELS "device;watchdog")
  if(TARGET depthcue_watchdog_tests)
    target_compile_definitions(depthcue_watchdog_tests PRIVATE DEPTHCUED_PATH="$<TARGET_FILE:depthcued>")
    add_dependencies(depthcue_watchdog_tests depthcued)
  endif()
endif()
