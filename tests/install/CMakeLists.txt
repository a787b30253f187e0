# The install and the version (label install; tools/run-tests.sh runs them, so CI does):
#   install.versions  every program of the build answers --version with the project
#                     version (taken from CMake here, not written into the test)
#   install.consumer  cmake --install into a temporary prefix, programs built outside
#                     the project against it (C++ and C, find_package and pkg-config)
#                     run against the installed depthcued (install_test.sh)
set(programs "")
foreach(t depthcued depthcue-ctl depthcue-render depthcue-eval depthcue-camera-bench depthcue-bench)
  if(TARGET ${t})
    list(APPEND programs "${t}=$<TARGET_FILE:${t}>")
  endif()
endforeach()
if(TARGET depthcue_usb_device)
  list(APPEND programs "depthcue-usb-gadget.sh=${PROJECT_BINARY_DIR}/device/usb/depthcue-usb-gadget.sh")
endif()
# Not in the sanitizer and fuzz builds: they build the tests, not every program.
if(programs AND NOT DEPTHCUE_SANITIZE AND NOT DEPTHCUE_FUZZ)
  add_test(NAME install.versions
           COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/check_versions.sh ${PROJECT_VERSION} ${programs})
  set_tests_properties(install.versions PROPERTIES LABELS install TIMEOUT 120)
endif()

if(NOT TARGET depthcue_host OR NOT TARGET depthcue_host_c OR NOT TARGET depthcued OR NOT TARGET depthcue-ctl)
  message(STATUS "depthcue: no install.consumer test (needs the host SDK, depthcued and depthcue-ctl)")
  return()
endif()
find_program(DEPTHCUE_PKG_CONFIG pkg-config)
find_program(DEPTHCUE_READELF readelf)
find_program(DEPTHCUE_NM nm)
if(NOT DEPTHCUE_PKG_CONFIG OR NOT DEPTHCUE_READELF OR NOT DEPTHCUE_NM)
  message(STATUS "depthcue: no install.consumer test (needs pkg-config, readelf and nm)")
  return()
endif()
if(DEPTHCUE_SANITIZE OR DEPTHCUE_FUZZ)
  # Those builds build the tests, not every program an install needs, and the
  # installed libraries would need the sanitizer runtime the consumers do not bring.
  return()
endif()
add_test(NAME install.consumer COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/install_test.sh)
set_tests_properties(install.consumer PROPERTIES
  LABELS install TIMEOUT 300
  ENVIRONMENT "BUILD_DIR=${PROJECT_BINARY_DIR};SOURCE_DIR=${PROJECT_SOURCE_DIR};WORK_DIR=${CMAKE_CURRENT_BINARY_DIR}/work;VERSION=${PROJECT_VERSION};SOVERSION=${DEPTHCUE_SOVERSION};LIBDIR=${CMAKE_INSTALL_LIBDIR};PYTHON_DIR=${DEPTHCUE_PYTHON_INSTALL_DIR};CMAKE=${CMAKE_COMMAND};GENERATOR=${CMAKE_GENERATOR};CC=${CMAKE_C_COMPILER};CXX=${CMAKE_CXX_COMPILER}")
