# The version (label install; tools/run-tests.sh runs it, so CI does):
#   install.versions  every program of the build answers --version with the project
#                     version (taken from CMake here, not written into the test)
set(programs "")
foreach(t depthcued depthcue-ctl depthcue-render depthcue-eval depthcue-camera-bench depthcue-bench)
  if(TARGET ${t})
    list(APPEND programs "${t}=$<TARGET_FILE:${t}>")
  endif()
endforeach()
if(TARGET depthcue_usb_device)
  list(APPEND programs "depthcue-usb-gadget.sh=${PROJECT_BINARY_DIR}/device/usb/depthcue-usb-gadget.sh")
endif()
if(programs)
  add_test(NAME install.versions
           COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/check_versions.sh ${PROJECT_VERSION} ${programs})
  set_tests_properties(install.versions PROPERTIES LABELS install TIMEOUT 120)
endif()
