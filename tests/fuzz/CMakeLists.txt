# libFuzzer targets for every decoder and parser that reads bytes from outside
# (docs/FUZZING.md), built only with DEPTHCUE_FUZZ=ON (clang; cmake/DepthcueFuzz.cmake).
#
# Each target (fuzz_X) is a CTest test (fuzz.X) labelled `fuzz` that runs for DEPTHCUE_FUZZ_SECONDS
# from its seed corpus (corpus/<target>, committed; make_seeds.cpp writes it) and
# fails on a crash, a leak, a sanitizer report, an input slower than 10 s or one
# that needs over 2 GB. New inputs the run finds go to the build dir
# (fuzz-corpus/<target>), never into the committed corpus; a crashing input is
# written to fuzz-artifacts/<target>/.
#
#   cmake --build build-fuzz --target depthcue_fuzzers && ctest --test-dir build-fuzz -L fuzz

# Ordinary tests (every build) of what the targets found, where the reader's own
# tests belong to another folder's owner.
depthcue_add_gtest(depthcue_fuzz_regression_tests SOURCES regression_test.cpp LIBS depthcue_stereo LABELS io)

if(NOT DEPTHCUE_FUZZ)
  return()
endif()
set(DEPTHCUE_FUZZ_SECONDS 15 CACHE STRING "How long each fuzz target runs as a CTest test (s)")

add_custom_target(depthcue_fuzzers)

# depthcue_add_fuzzer(NAME SOURCES... LIBS...)
function(depthcue_add_fuzzer name)
  cmake_parse_arguments(F "" "" "SOURCES;LIBS" ${ARGN})
  add_executable(${name} ${F_SOURCES})
  target_link_libraries(${name} PRIVATE ${F_LIBS} depthcue_warnings)
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR} ${PROJECT_SOURCE_DIR}/tests)
  target_link_options(${name} PRIVATE -fsanitize=fuzzer)
  add_dependencies(depthcue_fuzzers ${name})
  set(work ${CMAKE_CURRENT_BINARY_DIR}/fuzz-corpus/${name})
  set(artifacts ${CMAKE_CURRENT_BINARY_DIR}/fuzz-artifacts/${name}/)
  file(MAKE_DIRECTORY ${work} ${artifacts})
  string(REGEX REPLACE "^fuzz_" "" short ${name})
  add_test(NAME fuzz.${short}
           COMMAND ${name} -max_total_time=${DEPTHCUE_FUZZ_SECONDS} -timeout=10 -rss_limit_mb=2048
                   -print_final_stats=1 -artifact_prefix=${artifacts}
                   ${work} ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${name})
  set_tests_properties(fuzz.${short} PROPERTIES LABELS fuzz TIMEOUT 300
                       ENVIRONMENT "ASAN_OPTIONS=detect_leaks=1;UBSAN_OPTIONS=print_stacktrace=1")
endfunction()

if(TARGET depthcue_protocol)
  depthcue_add_fuzzer(fuzz_framing SOURCES fuzz_framing.cpp LIBS depthcue_protocol)
  depthcue_add_fuzzer(fuzz_proto_adapter SOURCES fuzz_proto_adapter.cpp LIBS depthcue_protocol)
  depthcue_add_fuzzer(fuzz_config_json SOURCES fuzz_config_json.cpp LIBS depthcue_protocol)
  depthcue_add_fuzzer(fuzz_assignment SOURCES fuzz_assignment.cpp LIBS depthcue_protocol)
endif()
depthcue_add_fuzzer(fuzz_usb_wire SOURCES fuzz_usb_wire.cpp LIBS depthcue_usb_wire depthcue_usb_uri)
depthcue_add_fuzzer(fuzz_pfm SOURCES fuzz_pfm.cpp LIBS depthcue_sdk)
depthcue_add_fuzzer(fuzz_pnm SOURCES fuzz_pnm.cpp LIBS depthcue_sdk)
depthcue_add_fuzzer(fuzz_disparity_file SOURCES fuzz_disparity_file.cpp LIBS depthcue_sdk)
depthcue_add_fuzzer(fuzz_calibration SOURCES fuzz_calibration.cpp LIBS depthcue_stereo)
if(TARGET depthcue_codec)
  depthcue_add_fuzzer(fuzz_jpeg SOURCES fuzz_jpeg.cpp LIBS depthcue_codec)
endif()

# The seed corpus writer (an ordinary program): depthcue-fuzz-seeds <corpus folder>.
if(TARGET depthcue_protocol AND TARGET depthcue_codec)
  add_executable(depthcue-fuzz-seeds make_seeds.cpp)
  target_link_libraries(depthcue-fuzz-seeds PRIVATE depthcue_protocol depthcue_codec depthcue_usb_wire
                        depthcue_warnings)
  add_dependencies(depthcue_fuzzers depthcue-fuzz-seeds)
endif()
