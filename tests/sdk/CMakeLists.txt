# Tests of the core SDK: parameters, per-pixel formulas, and the CPU reference held
# to the properties listed in ALGORITHM.md. Synthetic inputs with known answers run
# everywhere; the real-scene tests need OpenCV to read the PNGs in tests/data.
depthcue_add_gtest(depthcue_sdk_tests
  SOURCES test_params.cpp test_pixel_formulas.cpp test_atrous.cpp test_disparity_refinement.cpp
          test_recompose.cpp test_pipeline.cpp test_fill_median.cpp test_parse_number.cpp
  LIBS depthcue_sdk depthcue_backends)
if(DEPTHCUE_HAVE_OPENCV)
  depthcue_add_gtest(depthcue_sdk_real_scene_tests
    SOURCES test_real_scenes.cpp
    LIBS depthcue_sdk ${OpenCV_LIBS})
  if(TARGET depthcue_sdk_real_scene_tests)
    target_include_directories(depthcue_sdk_real_scene_tests PRIVATE ${OpenCV_INCLUDE_DIRS})
  endif()
endif()
# The temporal disparity filter's CPU implementation (depthcue/temporal_filter.h); its
# own binary, because it counts allocations. The CUDA twin's tests are in tests/cuda
# (emulation and GPU parity).
depthcue_add_gtest(depthcue_temporal_filter_tests
  SOURCES test_temporal_filter.cpp
  LIBS depthcue_sdk)
# Focus on the nearest obstacle: its own binary, because it counts allocations.
depthcue_add_gtest(depthcue_nearest_focus_tests
  SOURCES test_nearest_focus.cpp
  LIBS depthcue_sdk)
# BoundedQueue (depthcue/bounded_queue.h), the hand-over between every two threads of
# the device and the SDK: its own binary with the label `concurrency`, so that the
# tsan preset runs it.
depthcue_add_gtest(depthcue_bounded_queue_tests
  SOURCES test_bounded_queue.cpp
  LIBS depthcue_sdk
  LABELS concurrency)

# The image-file I/O (sdk/core/src/io, and its OpenCV part sdk/core/src/cv in io/cv/).
depthcue_add_subdirectories(io)
