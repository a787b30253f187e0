# tests/usb: the USB transport's tests (docs/USB.md).
#   depthcue_usb_unit_tests  run everywhere: usb:// addresses, the wire contract,
#                            the FunctionFS descriptors, the listen address, the
#                            host side's errors with no device attached
#   vm.usb, vm.usb_super     the transport through a real USB stack (label vm): boots
#                            the VM (tests/vm, module group usb: dummy_hcd + FunctionFS)
#                            and runs depthcue_usb_vm_tests there (in_vm.sh)
#   vm.depthcued_usb         end to end in the VM: depthcued --listen usb, depthcue-ctl
#                            and the host SDK over usb:// (vm_depthcued_usb.sh)
set(unit_sources test_usb_uri.cpp)
set(unit_libs depthcue_usb_uri)
if(TARGET depthcue_usb_device)
  list(APPEND unit_sources test_usb_wire.cpp)
  list(APPEND unit_libs depthcue_usb_device)
endif()
if(TARGET depthcue_usb_host)
  list(APPEND unit_sources test_usb_host.cpp)
  list(APPEND unit_libs depthcue_usb_host)
endif()
depthcue_add_gtest(depthcue_usb_unit_tests SOURCES ${unit_sources} LIBS ${unit_libs} LABELS usb)

if(NOT TARGET depthcue_usb_device OR NOT TARGET depthcue_usb_host OR NOT DEPTHCUE_HAVE_GTEST)
  message(STATUS "depthcue: skipping the USB VM tests (needs the device and host USB libraries and GoogleTest)")
  return()
endif()

# Built here, run inside the VM only (not registered with gtest_discover_tests:
# outside the VM every case would skip).
add_executable(depthcue_usb_vm_tests test_usb_vm.cpp vm_usb_util.cpp)
target_link_libraries(depthcue_usb_vm_tests PRIVATE depthcue_usb_device depthcue_usb_host
                      GTest::gtest GTest::gtest_main depthcue_warnings)
target_compile_definitions(depthcue_usb_vm_tests PRIVATE DEPTHCUE_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
add_executable(depthcue_usb_probe usb_probe.cpp)
target_link_libraries(depthcue_usb_probe PRIVATE depthcue_usb_host depthcue_protocol depthcue_warnings)
add_dependencies(depthcue_usb_vm_tests depthcue_usb_probe)

# vm.usb: high speed (dummy_hcd's default); vm.usb_super: the same at 5 Gbit/s.
# Throughput lines go to <build>/vmtest/runs/<name>/usb_throughput.txt.
include(${PROJECT_SOURCE_DIR}/tests/vm/DepthcueVmTest.cmake)
depthcue_add_vm_test(NAME vm.usb
  COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/in_vm.sh gtest $<TARGET_FILE:depthcue_usb_vm_tests>
  GROUPS usb ENV DCUSB_SPEED=high DCUSB_BENCH_MIB=16 TIMEOUT 400)
depthcue_add_vm_test(NAME vm.usb_super
  COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/in_vm.sh gtest $<TARGET_FILE:depthcue_usb_vm_tests>
  GROUPS usb APPEND "dummy_hcd.is_super_speed=Y" ENV DCUSB_SPEED=super DCUSB_BENCH_MIB=16 TIMEOUT 400)

# End to end: depthcued --listen usb, depthcue-ctl and the host SDK over usb://
# (vm_depthcued_usb.sh, with depthcue_usb_sdk_client as the SDK's integrator).
if(TARGET depthcue_host AND TARGET depthcued AND TARGET depthcue-ctl)
  add_executable(depthcue_usb_sdk_client usb_sdk_client.cpp)
  target_link_libraries(depthcue_usb_sdk_client PRIVATE depthcue_host depthcue_warnings)
  target_link_options(depthcue_usb_sdk_client PRIVATE -Wl,--as-needed)
  # depthcued listens on usb:/dev/usb-ffs/depthcue behind dummy_hcd; the script
  # prints its steps and the SDK's frame rates (e2e_usb.txt in the run folder).
  # It runs the CPU pipeline inside the emulated machine (small frames, one thread:
  # about 2 minutes alone, docs/BENCHMARKS.md); beside the heaviest other tests on 2
  # cores it ran past its limit. So it
  # runs alone (PROCESSORS 2), and tools/ctest-costs/default.txt leaves it out, which
  # puts it at the end of a fresh run instead of in the middle of the heaviest tests.
  depthcue_add_vm_test(NAME vm.depthcued_usb
    COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/in_vm.sh run sh ${CMAKE_CURRENT_SOURCE_DIR}/vm_depthcued_usb.sh
            $<TARGET_FILE:depthcued> $<TARGET_FILE:depthcue-ctl> $<TARGET_FILE:depthcue_usb_sdk_client>
    GROUPS usb ENV DCUSB_SPEED=high TIMEOUT 540 PROCESSORS 2)
endif()

# The integration's parts that need no USB stack: listen addresses, several
# listeners, ControlServer::start(StreamAcceptor), the SDK's usb:// errors and
# discovery, depthcue-ctl's help and discover --usb.
if(TARGET depthcue_device AND TARGET depthcue_host)
  depthcue_add_gtest(depthcue_usb_service_tests SOURCES test_usb_service.cpp
    LIBS depthcue_device depthcue_host LABELS usb)
  if(TARGET depthcue_usb_service_tests)
    if(TARGET depthcue_usb_host)
      target_compile_definitions(depthcue_usb_service_tests PRIVATE DEPTHCUE_TEST_SDK_USB=1)
    endif()
    if(TARGET depthcue-ctl)
      target_compile_definitions(depthcue_usb_service_tests PRIVATE DEPTHCUE_CTL_PATH="$<TARGET_FILE:depthcue-ctl>")
      add_dependencies(depthcue_usb_service_tests depthcue-ctl)
    endif()
  endif()
endif()

# Not a CTest (it takes a minute or two under emulation): the USB section of
# docs/BENCHMARKS.md gives the command (tests/vm/run.sh ... vm_usb_service_bench.sh).
if(TARGET depthcue_host AND TARGET depthcue_device)
  add_executable(depthcue_usb_service_bench usb_service_bench.cpp)
  target_link_libraries(depthcue_usb_service_bench PRIVATE depthcue_device depthcue_host depthcue_usb_device
                        depthcue_warnings)
endif()
