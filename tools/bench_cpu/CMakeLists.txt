# depthcue-bench-cpu: Google Benchmark of each CPU-reference stage and the whole
# pipeline at 0.5, 1 and 2 MPix, with OpenCV's bilateralFilter (d = 9) on the same
# image as the anchor. Results: docs/BENCHMARKS.md.
if(DEPTHCUE_HAVE_BENCHMARK AND DEPTHCUE_HAVE_OPENCV)
  add_executable(depthcue-bench-cpu bench_cpu.cpp)
  target_link_libraries(depthcue-bench-cpu PRIVATE depthcue_sdk benchmark::benchmark ${OpenCV_LIBS} depthcue_warnings)
  target_include_directories(depthcue-bench-cpu PRIVATE ${OpenCV_INCLUDE_DIRS})
  target_compile_definitions(depthcue-bench-cpu PRIVATE DEPTHCUE_TEST_DATA_DIR="${PROJECT_SOURCE_DIR}/tests/data")
else()
  message(STATUS "depthcue: skipping depthcue-bench-cpu (needs Google Benchmark and OpenCV)")
endif()
