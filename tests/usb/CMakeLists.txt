# tests/usb: the USB transport's tests (docs/USB.md).
#   depthcue_usb_unit_tests  run everywhere: usb:// addresses, the wire contract,
#                            the FunctionFS descriptors, the listen address
#   usb.vm (label vm)        the transport through a real USB stack: boots the VM
#                            (tests/vm, module group usb: dummy_hcd + FunctionFS) and
#                            runs depthcue_usb_vm_tests there (run_vm_tests.sh)
if(TARGET depthcue_usb_device)
  depthcue_add_gtest(depthcue_usb_unit_tests
    SOURCES test_usb_uri.cpp test_usb_wire.cpp
    LIBS depthcue_usb_uri depthcue_usb_device
    LABELS usb)
else()
  depthcue_add_gtest(depthcue_usb_unit_tests SOURCES test_usb_uri.cpp LIBS depthcue_usb_uri LABELS usb)
endif()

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

if(NOT DEFINED DEPTHCUE_VM_CACHE)
  set(DEPTHCUE_VM_CACHE "${CMAKE_BINARY_DIR}/vm-cache" CACHE PATH
      "Cache of the VM test harness (tests/vm/setup.sh --cache): kernel, modules, initramfs")
endif()
# usb.vm: high speed (dummy_hcd's default); usb.vm.super: the same at 5 Gbit/s.
foreach(speed high super)
  set(name usb.vm)
  if(speed STREQUAL "super")
    set(name usb.vm.super)
  endif()
  add_test(NAME ${name}
    COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/run_vm_tests.sh
            --build ${CMAKE_BINARY_DIR} --cache ${DEPTHCUE_VM_CACHE}
            --out ${CMAKE_CURRENT_BINARY_DIR}/vm-out-${speed} --speed ${speed})
  # 77: the VM cannot run on this machine (not x86_64, no qemu): skipped, with why.
  set_tests_properties(${name} PROPERTIES LABELS "vm;usb" TIMEOUT 900 SKIP_RETURN_CODE 77
                       RESOURCE_LOCK depthcue_vm)
endforeach()
