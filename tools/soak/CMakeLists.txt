# depthcue-soak: depthcued on loopback for a bounded time with faults (clients that
# keep up, churn, stall and drop; configuration changes; the Aravis fake camera
# lost and back; corrupt config files; saves cut short by kill -9), judged by its
# RSS, fds and threads (docs/BENCHMARKS.md, "Soak"). CTest runs a 60 s version
# (label soak).

# The network namespace of its own, a library without dependencies: the Aravis
# loopback tests (tests/capture/aravis) enter theirs with it too.
add_library(depthcue_loopback_namespace STATIC loopback_namespace.cpp)
target_include_directories(depthcue_loopback_namespace PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(depthcue_loopback_namespace PRIVATE depthcue_warnings)

if(NOT TARGET depthcue_host OR NOT TARGET depthcued OR NOT TARGET CLI11::CLI11
   OR NOT TARGET nlohmann_json::nlohmann_json)
  message(STATUS "depthcue: skipping depthcue-soak (needs the host SDK, depthcued, CLI11 and nlohmann_json)")
  return()
endif()
add_library(depthcue_soak_lib STATIC
  child_process.cpp
  growth.cpp
  proc_stats.cpp
  raw_client.cpp
  save_kill.cpp
  soak.cpp
  soak_report.cpp)
target_include_directories(depthcue_soak_lib PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(depthcue_soak_lib PUBLIC depthcue_host depthcue_protocol depthcue_loopback_namespace
                                               nlohmann_json::nlohmann_json
                                        PRIVATE depthcue_warnings)
add_executable(depthcue-soak main.cpp)
target_link_libraries(depthcue-soak PRIVATE depthcue_soak_lib CLI11::CLI11 depthcue_warnings)

# The device's configuration store alone, for the kill -9 tries at a few ms each:
# config_store.cpp compiled into a small program that links only what the store
# needs (depthcued itself loads about 200 shared libraries at every start).
add_executable(depthcue-soak-store-saver store_saver.cpp ${PROJECT_SOURCE_DIR}/device/service/src/config_store.cpp)
target_include_directories(depthcue-soak-store-saver PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}
                                                             ${PROJECT_SOURCE_DIR}/device/service/include)
target_link_libraries(depthcue-soak-store-saver PRIVATE depthcue_protocol depthcue_sdk Threads::Threads
                                                        depthcue_warnings)
target_link_options(depthcue-soak-store-saver PRIVATE -Wl,--as-needed)
target_compile_definitions(depthcue-soak PRIVATE
  DEPTHCUE_SOAK_STORE_SAVER="$<TARGET_FILE:depthcue-soak-store-saver>")
# A leak planted in depthcued (depthcue-soak --daemon-preload), to show that the
# rule sees one: an fd and 256 KiB of heap per accepted connection.
add_library(depthcue_soak_leak_shim MODULE leak_shim.cpp)
target_link_libraries(depthcue_soak_leak_shim PRIVATE ${CMAKE_DL_LIBS} depthcue_warnings)
# The soak starts both: building it builds them too.
add_dependencies(depthcue-soak depthcued depthcue-soak-store-saver)

# The 60 s version: every fault and client kind once or more, the camera lost
# once, up to 1000 kill -9 tries of the configuration store and, beside them,
# depthcued's own for the whole minute; every try must pass, and at least 100 and
# 5 must have run (floors that catch a loop that does not run: at a load average
# of 20 here a minute made about 300 and 10; alone, a store try took about 80 ms
# here, so a quiet machine should make the 1000).
# RUN_SERIAL: its clients must keep up and its samples mean something only
# without other tests competing for the two cores of a CI machine. Exit status 77
# (no network namespace or no aravis-tools here) is a skip.
find_program(DEPTHCUE_SOAK_FAKE_CAMERA arv-fake-gv-camera-0.8)
if(DEPTHCUE_TESTS AND DEPTHCUE_SOAK_FAKE_CAMERA)
  set(_soak_floors --save-kills-required 100 --daemon-kills-required 5)
  if(DEPTHCUE_SANITIZE)
    # Every process runs several times slower under the sanitizers: any number of
    # tries, each passing (and depthcued's leaks, if any, fail its clean stop).
    set(_soak_floors --save-kills-required 1 --daemon-kills-required 1)
  endif()
  add_test(NAME soak.60s
           COMMAND depthcue-soak --depthcued $<TARGET_FILE:depthcued> --fake-camera ${DEPTHCUE_SOAK_FAKE_CAMERA}
                   --duration-s 60 --save-kills 1000 ${_soak_floors}
                   --out ${CMAKE_CURRENT_BINARY_DIR}/soak-60s)
  set_tests_properties(soak.60s PROPERTIES LABELS soak RUN_SERIAL TRUE TIMEOUT 240 SKIP_RETURN_CODE 77)
  # The sanitizer builds build only test programs (tests/CMakeLists.txt's aggregate targets).
  set_property(GLOBAL APPEND PROPERTY DEPTHCUE_TEST_EXECUTABLES depthcue-soak)
  set_property(GLOBAL APPEND PROPERTY DEPTHCUE_TEST_LABELS soak)
  set_property(GLOBAL APPEND PROPERTY DEPTHCUE_TEST_EXECUTABLES_soak depthcue-soak)
elseif(DEPTHCUE_TESTS)
  message(STATUS "depthcue: no soak test: arv-fake-gv-camera-0.8 (aravis-tools) not found")
endif()
