# depthcue-eval: stereo backends + disparity refinement against ground truth
# (docs/STEREO.md, results in docs/STEREO_EVAL.md). Builds without
# OpenCV (the GPU machine: PPM/PGM/PFM data only); with OpenCV it reads the
# datasets' PNG/JPEG files as they are. depthcue-stereo-convert (OpenCV) writes
# the portable copy of a data folder.
add_library(depthcue_eval_lib STATIC dataset.cpp render_fidelity.cpp sgm_overrides.cpp)
target_include_directories(depthcue_eval_lib PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(depthcue_eval_lib PUBLIC depthcue_stereo depthcue_sdk PRIVATE depthcue_warnings depthcue_opt)
if(TARGET depthcue_sdk_cv)
  target_link_libraries(depthcue_eval_lib PUBLIC depthcue_sdk_cv)
  target_compile_definitions(depthcue_eval_lib PRIVATE DEPTHCUE_EVAL_WITH_OPENCV=1)
endif()

add_executable(depthcue-eval eval_main.cpp)
target_link_libraries(depthcue-eval PRIVATE depthcue_eval_lib depthcue_stereo_all depthcue_warnings depthcue_opt)
# json_escape from depthcue-bench's header-only statistics (tools/bench/bench_stats.h).
target_include_directories(depthcue-eval PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/../bench)
install(TARGETS depthcue-eval RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR} COMPONENT tools)

if(TARGET depthcue_sdk_cv)
  add_executable(depthcue-stereo-convert convert_main.cpp)
  target_link_libraries(depthcue-stereo-convert PRIVATE depthcue_eval_lib depthcue_sdk_cv depthcue_warnings)
else()
  message(STATUS "depthcue: skipping depthcue-stereo-convert (needs OpenCV)")
endif()
