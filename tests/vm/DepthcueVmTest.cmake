# depthcue VM tests (tests/vm/README in docs/CAPTURE.md, "The VM test harness").
#
#   depthcue_add_vm_test(NAME <ctest name> COMMAND <exe or $<TARGET_FILE:..>> [args...]
#                        [GROUPS v4l2[,usb]] [APPEND "<kernel command line>"]
#                        [TIMEOUT <s>] [ENV NAME=VALUE ...])
#
# Registers a CTest test (label "vm") that boots Debian's kernel in qemu (tests/vm/run.sh)
# and runs COMMAND inside it, chrooted into this machine's / (so a binary of this build
# tree runs unchanged). Every such test requires the fixture "depthcue_vm", whose set-up
# test "vm.setup" (tests/vm/setup.sh) downloads and builds what the VM needs into
# <build>/vmtest. Option DEPTHCUE_VM_TESTS (AUTO: on x86-64 Linux hosts) turns them off.
# Per folder: the variables below (DEPTHCUE_VM_ENABLED, _depthcue_vm_dir) are
# directory-scoped, so every folder that calls depthcue_add_vm_test includes this.
include_guard(DIRECTORY)

set(DEPTHCUE_VM_TESTS "AUTO" CACHE STRING "Register the VM tests (qemu + Debian kernel; label vm): AUTO, ON, OFF")
set(DEPTHCUE_VM_CACHE "${CMAKE_BINARY_DIR}/vmtest" CACHE PATH "Where the VM set-up step keeps its downloads and builds")
set(_depthcue_vm_dir "${CMAKE_CURRENT_LIST_DIR}")

set(DEPTHCUE_VM_ENABLED OFF)
if(DEPTHCUE_VM_TESTS STREQUAL "ON")
  set(DEPTHCUE_VM_ENABLED ON)
elseif(DEPTHCUE_VM_TESTS STREQUAL "AUTO")
  if(CMAKE_HOST_SYSTEM_NAME STREQUAL "Linux" AND CMAKE_HOST_SYSTEM_PROCESSOR MATCHES "^(x86_64|AMD64|amd64)$"
     AND CMAKE_SYSTEM_PROCESSOR MATCHES "^(x86_64|AMD64|amd64)$")
    set(DEPTHCUE_VM_ENABLED ON)
  else()
    message(STATUS "depthcue: VM tests off: they need an x86-64 Linux host and build "
                   "(host ${CMAKE_HOST_SYSTEM_NAME}/${CMAKE_HOST_SYSTEM_PROCESSOR}, target ${CMAKE_SYSTEM_PROCESSOR})")
  endif()
endif()
if(DEPTHCUE_VM_ENABLED)
  find_program(DEPTHCUE_QEMU_X86 qemu-system-x86_64)
  if(NOT DEPTHCUE_QEMU_X86)
    # Registered anyway: the vm.setup test then fails naming the missing tool, which is
    # what CI on a machine without tools/setup.sh should see.
    message(STATUS "depthcue: qemu-system-x86_64 not found: the VM tests will fail until tools/setup.sh has run")
  endif()
endif()

function(_depthcue_vm_setup_test)
  get_property(done GLOBAL PROPERTY DEPTHCUE_VM_SETUP_ADDED)
  if(done)
    return()
  endif()
  set_property(GLOBAL PROPERTY DEPTHCUE_VM_SETUP_ADDED ON)
  add_test(NAME vm.setup COMMAND bash ${_depthcue_vm_dir}/setup.sh --cache ${DEPTHCUE_VM_CACHE})
  set_tests_properties(vm.setup PROPERTIES FIXTURES_SETUP depthcue_vm LABELS vm TIMEOUT 900
                       RESOURCE_LOCK depthcue_vm_cache)
endfunction()

function(depthcue_add_vm_test)
  cmake_parse_arguments(V "" "NAME;GROUPS;APPEND;TIMEOUT;PROCESSORS" "COMMAND;ENV" ${ARGN})
  if(NOT DEPTHCUE_VM_ENABLED)
    return()
  endif()
  if(NOT V_NAME OR NOT V_COMMAND)
    message(FATAL_ERROR "depthcue_add_vm_test: NAME and COMMAND are required")
  endif()
  if(NOT V_GROUPS)
    set(V_GROUPS v4l2)
  endif()
  if(NOT V_TIMEOUT)
    set(V_TIMEOUT 300)
  endif()
  _depthcue_vm_setup_test()
  set(args --cache ${DEPTHCUE_VM_CACHE} --out ${CMAKE_BINARY_DIR}/vmtest/runs/${V_NAME}
           --groups ${V_GROUPS} --timeout ${V_TIMEOUT})
  if(V_APPEND)
    list(APPEND args --append "${V_APPEND}")
  endif()
  foreach(e ${V_ENV})
    list(APPEND args --env "${e}")
  endforeach()
  math(EXPR ctest_timeout "${V_TIMEOUT} + 30")
  add_test(NAME ${V_NAME} COMMAND bash ${_depthcue_vm_dir}/run.sh ${args} -- ${V_COMMAND})
  # One VM at a time: two emulated machines on a 2-core host slow each other down
  # (and the pacing of the tests' cameras with them).
  set_tests_properties(${V_NAME} PROPERTIES FIXTURES_REQUIRED depthcue_vm LABELS vm TIMEOUT ${ctest_timeout}
                       RESOURCE_LOCK depthcue_vm_qemu)
  # PROCESSORS N: CTest counts the test as N of its -j slots (2: alone on the default
  # test preset's 2), for a VM whose emulated programs keep the pace of real time.
  if(V_PROCESSORS)
    set_tests_properties(${V_NAME} PROPERTIES PROCESSORS ${V_PROCESSORS})
  endif()
endfunction()
