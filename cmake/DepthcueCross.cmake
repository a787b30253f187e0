# Cross builds (CMAKE_CROSSCOMPILING, e.g. the preset `arm64` with
# cmake/toolchains/aarch64-linux-gnu.cmake): which test executables CTest runs through
# the emulator (CMAKE_CROSSCOMPILING_EMULATOR, qemu-user). They get the CTest label
# `qemu`, and so the aggregate target depthcue_tests_qemu (tests/CMakeLists.txt) that
# builds only them and what they link.
#
# The list is a subset that runs in-process: tests that start another program of this
# build (depthcued, depthcue-ctl, a preloaded library) or a Python script would have the
# kernel exec an aarch64 file, which needs binfmt_misc; these are left out. So are the
# components this build has not (OpenCV, H.264, Aravis, GStreamer, Python: see
# docs/ARCHITECTURE.md, "Build variants"), and the synthetic camera's own tests
# (depthcue_sim_tests: CPU-bound renders, a fifth of the emulated run's time; the device
# tests run the simulated camera through the service). The test preset arm64 leaves out
# a few more cases by name (CMakePresets.json, and the reasons in "Build variants").
set(DEPTHCUE_EMULATOR_TESTS
    depthcue_sdk_tests                      # core: params, per-pixel formulas, the CPU reference pipeline
    depthcue_temporal_filter_tests
    depthcue_bounded_queue_tests            # the thread hand-over of device and SDK
    depthcue_protocol_tests                 # framing, adapter, TCP on loopback, discovery, auth
    depthcue_codec_tests                    # JPEG (TurboJPEG)
    depthcue_device_tests                   # the service over loopback with the simulated camera
    depthcue_host_tests                     # the host SDK and its C ABI against an in-process device
    depthcue_usb_unit_tests                 # the USB wire format and usb:// addresses
    CACHE STRING "Test executables a cross build runs through CMAKE_CROSSCOMPILING_EMULATOR (label qemu)")
# CI's subset (tools/cross-arm64.sh --ci, DEPTHCUE_EMULATOR_TESTS_SUBSET=ci): the tests of
# the libraries whose code depends on the target's types and layout (parsing, framing,
# wire formats, the pixel formulas, the codec), not the service's and the host SDK's
# (two thirds of the emulated run's time). Those are the same C++ as on x86-64, where
# CI runs them plain and under ASan and TSan; and qemu-user on an x86-64 host keeps the
# host's stronger memory order, so it cannot show the aarch64 reorderings that threaded
# code might suffer on the board. `tools/cross-arm64.sh` without --ci runs all of them.
set(DEPTHCUE_EMULATOR_CI_TESTS
    depthcue_sdk_tests depthcue_temporal_filter_tests depthcue_bounded_queue_tests depthcue_protocol_tests
    depthcue_codec_tests depthcue_usb_unit_tests)
set(DEPTHCUE_EMULATOR_TESTS_SUBSET "all" CACHE STRING "Which qemu tests a cross build registers: all (DEPTHCUE_EMULATOR_TESTS) or ci")
set_property(CACHE DEPTHCUE_EMULATOR_TESTS_SUBSET PROPERTY STRINGS all ci)
if(DEPTHCUE_EMULATOR_TESTS_SUBSET STREQUAL "ci")
  set(DEPTHCUE_EMULATOR_TESTS ${DEPTHCUE_EMULATOR_CI_TESTS})
elseif(NOT DEPTHCUE_EMULATOR_TESTS_SUBSET STREQUAL "all")
  message(FATAL_ERROR "DEPTHCUE_EMULATOR_TESTS_SUBSET is '${DEPTHCUE_EMULATOR_TESTS_SUBSET}': expected all or ci")
endif()

if(CMAKE_CROSSCOMPILING)
  if(CMAKE_CROSSCOMPILING_EMULATOR)
    message(STATUS "depthcue: cross build for ${CMAKE_SYSTEM_PROCESSOR}; tests run through "
                   "${CMAKE_CROSSCOMPILING_EMULATOR} (label qemu: ${DEPTHCUE_EMULATOR_TESTS})")
  else()
    message(STATUS "depthcue: cross build for ${CMAKE_SYSTEM_PROCESSOR} without an emulator "
                   "(qemu-user not found): the tests are built, CTest cannot run them here")
  endif()
endif()
