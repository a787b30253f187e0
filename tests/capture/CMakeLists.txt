# Tests of the capture backends in device/capture (v4l2/ and the shared pairing), label
# capture (the Aravis backend's, in aravis/, are labelled aravis):
#   depthcue_capture_pairing_tests  the stereo pairing shared by V4L2 and Aravis, host only (runs everywhere)
#   depthcue_capture_pacer_tests    the clock of the test-pattern, synthetic and replay sources
#   depthcue_capture_statistics_tests  capture counters into the service's statistics and the protocol
#   depthcue_capture_v4l2_tests     settings, conversions, errors without a device (host)
#   depthcue_capture_v4l2_source_tests  the "v4l2" FrameSource registration (host)
#   depthcue_capture_v4l2_vm_tests  real V4L2 drivers (vivid, v4l2loopback) inside the
#                                   VM of tests/vm: CTest test vm.capture_v4l2, label vm
depthcue_add_subdirectories(aravis)  # device/capture/aravis

if(TARGET depthcue_capture_pairing)
  depthcue_add_gtest(depthcue_capture_pairing_tests
    SOURCES test_stereo_pairer.cpp
    LIBS depthcue_capture_pairing
    LABELS capture)
endif()
# The pacing of the sources that make their own frames (test pattern, synthetic, replay).
if(TARGET depthcue_capture)
  depthcue_add_gtest(depthcue_capture_pacer_tests
    SOURCES test_frame_pacer.cpp
    LIBS depthcue_capture
    LABELS capture)
endif()
# The capture counters into the device service's statistics and through the protocol
# (no camera needed).
if(TARGET depthcue_device)
  depthcue_add_gtest(depthcue_capture_statistics_tests
    SOURCES test_capture_statistics.cpp
    LIBS depthcue_device depthcue_capture
    LABELS capture)
endif()

if(NOT TARGET depthcue_capture_v4l2)
  message(STATUS "depthcue: skipping the V4L2 tests (tests/capture): depthcue_capture_v4l2 is not built")
  return()
endif()
depthcue_add_gtest(depthcue_capture_v4l2_tests
  SOURCES test_v4l2_config.cpp
  LIBS depthcue_capture_v4l2
  LABELS capture)
if(TARGET depthcue_capture_v4l2_source)
  depthcue_add_gtest(depthcue_capture_v4l2_source_tests
    SOURCES test_v4l2_frame_source.cpp
    LIBS depthcue_capture_v4l2_source depthcue_capture_v4l2 depthcue_capture
    LABELS capture)
endif()

if(NOT DEPTHCUE_HAVE_GTEST OR NOT TARGET depthcue_capture_v4l2_source OR NOT TARGET depthcue_sdk_cv)
  message(STATUS "depthcue: skipping vm.capture_v4l2: needs GoogleTest, the v4l2 FrameSource "
                 "(device/capture) and depthcue_sdk_cv (OpenCV, to read the Middlebury PNGs)")
  return()
endif()
# The Middlebury views the VM test feeds to v4l2loopback, as cropped PPMs made at build
# time: the test binary then needs no OpenCV (loading its 141 shared libraries over 9p
# under emulation costs many seconds).
set(vm_frame_w 448)
set(vm_frame_h 368)
set(vm_frames_dir ${CMAKE_CURRENT_BINARY_DIR}/vm_frames)
add_executable(depthcue_capture_vm_frames make_vm_frames.cpp)
target_link_libraries(depthcue_capture_vm_frames PRIVATE depthcue_sdk_cv depthcue_warnings)
set(vm_frames "")
foreach(scene cones teddy)
  foreach(view im2 im6)
    list(APPEND vm_frames ${vm_frames_dir}/${scene}_${view}.ppm)
  endforeach()
endforeach()
add_custom_command(OUTPUT ${vm_frames}
  COMMAND ${CMAKE_COMMAND} -E make_directory ${vm_frames_dir}
  COMMAND depthcue_capture_vm_frames ${PROJECT_SOURCE_DIR}/tests/data ${vm_frames_dir} ${vm_frame_w} ${vm_frame_h}
  DEPENDS depthcue_capture_vm_frames
          ${PROJECT_SOURCE_DIR}/tests/data/middlebury2003/cones/im2.png ${PROJECT_SOURCE_DIR}/tests/data/middlebury2003/cones/im6.png
          ${PROJECT_SOURCE_DIR}/tests/data/middlebury2003/teddy/im2.png ${PROJECT_SOURCE_DIR}/tests/data/middlebury2003/teddy/im6.png
  COMMENT "VM test frames: Middlebury views as ${vm_frame_w}x${vm_frame_h} PPM")
add_custom_target(depthcue_capture_vm_frames_data ALL DEPENDS ${vm_frames})

# Not discovered by CTest on the host: it runs inside the VM (it skips outside).
add_executable(depthcue_capture_v4l2_vm_tests v4l2_vm_test.cpp vm_test_util.cpp)
add_dependencies(depthcue_capture_v4l2_vm_tests depthcue_capture_vm_frames_data)
target_link_libraries(depthcue_capture_v4l2_vm_tests PRIVATE
  depthcue_capture_v4l2_source depthcue_capture_v4l2 depthcue_codec depthcue_sdk
  GTest::gtest GTest::gtest_main depthcue_warnings)
target_compile_definitions(depthcue_capture_v4l2_vm_tests PRIVATE
  DEPTHCUE_VM_FRAMES_DIR="${vm_frames_dir}" DEPTHCUE_VM_FRAME_WIDTH=${vm_frame_w} DEPTHCUE_VM_FRAME_HEIGHT=${vm_frame_h})

include(${PROJECT_SOURCE_DIR}/tests/vm/DepthcueVmTest.cmake)
depthcue_add_vm_test(NAME vm.capture_v4l2
  COMMAND $<TARGET_FILE:depthcue_capture_v4l2_vm_tests> --gtest_color=no
  GROUPS v4l2
  APPEND "vivid.n_devs=2 vivid.node_types=0x1,0x1 v4l2loopback.devices=3 v4l2loopback.video_nr=10,11,12 v4l2loopback.exclusive_caps=1,1,1 v4l2loopback.max_buffers=8"
  TIMEOUT 240)

# End to end: depthcued --source v4l2:... in the VM, fed by depthcue_v4l2_feed, read
# back through the host SDK (depthcue_v4l2_e2e_client), the camera stopped and restarted.
add_executable(depthcue_v4l2_feed v4l2_feed.cpp vm_test_util.cpp)
add_dependencies(depthcue_v4l2_feed depthcue_capture_vm_frames_data)
target_link_libraries(depthcue_v4l2_feed PRIVATE depthcue_sdk depthcue_warnings)
target_compile_definitions(depthcue_v4l2_feed PRIVATE
  DEPTHCUE_VM_FRAMES_DIR="${vm_frames_dir}" DEPTHCUE_VM_FRAME_WIDTH=${vm_frame_w} DEPTHCUE_VM_FRAME_HEIGHT=${vm_frame_h})
if(TARGET depthcued AND TARGET depthcue_host)
  add_executable(depthcue_v4l2_e2e_client v4l2_e2e_client.cpp vm_test_util.cpp)
  add_dependencies(depthcue_v4l2_e2e_client depthcue_capture_vm_frames_data)
  target_link_libraries(depthcue_v4l2_e2e_client PRIVATE depthcue_host depthcue_sdk depthcue_warnings)
  # The SDK's file writer (OpenCV) is not used here: keep its 140 libraries out of
  # the VM's start-up.
  target_link_options(depthcue_v4l2_e2e_client PRIVATE -Wl,--as-needed)
  target_compile_definitions(depthcue_v4l2_e2e_client PRIVATE
    DEPTHCUE_VM_FRAMES_DIR="${vm_frames_dir}" DEPTHCUE_VM_FRAME_WIDTH=${vm_frame_w} DEPTHCUE_VM_FRAME_HEIGHT=${vm_frame_h})
  depthcue_add_vm_test(NAME vm.depthcued_v4l2
    COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/vm_depthcued_e2e.sh
            $<TARGET_FILE:depthcue_v4l2_feed> $<TARGET_FILE:depthcued> $<TARGET_FILE:depthcue_v4l2_e2e_client>
    GROUPS v4l2
    APPEND "v4l2loopback.devices=2 v4l2loopback.video_nr=10,11 v4l2loopback.exclusive_caps=1,1 v4l2loopback.max_buffers=8"
    TIMEOUT 300)
else()
  message(STATUS "depthcue: skipping vm.depthcued_v4l2: needs depthcued and the host SDK (depthcue_host) in this build")
endif()
