# End-to-end tests of the tools through their real executables.

# depthcue-eval: its render-fidelity measures, and the executable on a tiny
# synthetic dataset (the JSON cases need nlohmann_json).
if(TARGET depthcue-eval)
  set(_eval_test_libs depthcue_eval_lib)
  if(TARGET nlohmann_json::nlohmann_json)
    list(APPEND _eval_test_libs nlohmann_json::nlohmann_json)
  endif()
  depthcue_add_gtest(depthcue_eval_tests
    SOURCES test_eval.cpp
    LIBS ${_eval_test_libs})
  if(TARGET depthcue_eval_tests)
    target_compile_definitions(depthcue_eval_tests PRIVATE
      DEPTHCUE_EVAL_EXE="$<TARGET_FILE:depthcue-eval>"
      $<$<TARGET_EXISTS:nlohmann_json::nlohmann_json>:DEPTHCUE_EVAL_TESTS_JSON=1>
      # The opencv backend (StereoSGBM) is registered where depthcue_stereo_cv is built.
      $<$<TARGET_EXISTS:depthcue_stereo_cv>:DEPTHCUE_EVAL_TESTS_OPENCV=1>)
    add_dependencies(depthcue_eval_tests depthcue-eval)
  endif()
endif()

# tools/bench/bench_stats.h, header-only (depthcue-bench itself needs CUDA): the
# timing summary, and its JSON escaping held to nlohmann-json's output.
if(TARGET nlohmann_json::nlohmann_json)
  depthcue_add_gtest(depthcue_bench_stats_tests
    SOURCES test_bench_stats.cpp
    LIBS nlohmann_json::nlohmann_json)
  if(TARGET depthcue_bench_stats_tests)
    target_include_directories(depthcue_bench_stats_tests PRIVATE ${PROJECT_SOURCE_DIR}/tools/bench)
  endif()
endif()

if(TARGET depthcue-render)
  depthcue_add_gtest(depthcue_render_tests
    SOURCES test_render.cpp
    LIBS depthcue_sdk_cv depthcue_pipeline_all)
  if(TARGET depthcue_render_tests)
    target_compile_definitions(depthcue_render_tests PRIVATE
      DEPTHCUE_RENDER_EXE="$<TARGET_FILE:depthcue-render>")
    add_dependencies(depthcue_render_tests depthcue-render)
  endif()
endif()

# depthcue-camera-bench: its bookkeeping, and the executable against depthcued.
if(TARGET depthcue-camera-bench AND TARGET depthcued)
  depthcue_add_gtest(depthcue_camera_bench_tests
    SOURCES test_camera_bench.cpp
    LIBS depthcue_camera_report depthcue_protocol depthcue_device nlohmann_json::nlohmann_json)
  if(TARGET depthcue_camera_bench_tests)
    target_include_directories(depthcue_camera_bench_tests PRIVATE ${PROJECT_SOURCE_DIR}/tests/device)
    target_compile_definitions(depthcue_camera_bench_tests PRIVATE
      DEPTHCUE_CAMERA_BENCH_PATH="$<TARGET_FILE:depthcue-camera-bench>"
      DEPTHCUED_PATH="$<TARGET_FILE:depthcued>")
    add_dependencies(depthcue_camera_bench_tests depthcue-camera-bench depthcued)
  endif()
endif()

# depthcue-focus-eval's core: focus mode nearest on the synthetic street against
# the ground truth (with the stereo matcher and the refinement).
if(TARGET depthcue_focus_track)
  depthcue_add_gtest(depthcue_focus_track_tests
    SOURCES test_focus_track.cpp
    LIBS depthcue_focus_track)
endif()

# depthcue-soak's judges: the growth rule over a run's samples and the frame-counter
# check of a client that keeps up (the soak itself is the CTest test soak.60s).
if(TARGET depthcue_soak_lib)
  depthcue_add_gtest(depthcue_soak_tests
    SOURCES test_soak.cpp
    LIBS depthcue_soak_lib)
endif()
