# DEPTHCUE_SANITIZE: a build whose every C/C++ target (libraries, executables, tests)
# runs under sanitizers (docs/SECURITY.md, "Sanitizers"; the presets asan and tsan):
#   address   AddressSanitizer (with LeakSanitizer) and UndefinedBehaviorSanitizer;
#             any undefined operation aborts (-fno-sanitize-recover=undefined), so a
#             test that meets one fails instead of printing a line nobody reads
#   thread    ThreadSanitizer
# nvcc takes no sanitizer flags: such a build is CPU-only (DEPTHCUE_CUDA=OFF). The GPU
# code has its own checks (compute-sanitizer, tools/gpu/run_gpu_suite.sh).
# The build is optimised a little (-O1) whatever the build type, so that the image
# stages run at a useful speed; it keeps the frame pointer for whole stack traces and
# only line tables for debug information (-g1: file and line in every report, at half
# the size of -g, which the build time on two cores feels). The presets use build type
# Debug: assertions stay on, and depthcue_opt adds no -O3 after the -O1.
set(DEPTHCUE_SANITIZE "" CACHE STRING "Build everything under sanitizers: '' (none), address (ASan + UBSan), thread (TSan)")
set_property(CACHE DEPTHCUE_SANITIZE PROPERTY STRINGS "" address thread)
if(NOT DEPTHCUE_SANITIZE)
  return()
endif()
if(DEPTHCUE_HAVE_CUDA)
  message(FATAL_ERROR "DEPTHCUE_SANITIZE=${DEPTHCUE_SANITIZE}: configure with -DDEPTHCUE_CUDA=OFF "
                      "(nvcc takes no sanitizer flags)")
endif()
if(DEPTHCUE_FUZZ)
  message(FATAL_ERROR "DEPTHCUE_SANITIZE and DEPTHCUE_FUZZ are separate builds (the fuzz build has ASan and UBSan already)")
endif()
if(DEPTHCUE_SANITIZE STREQUAL "address")
  set(_depthcue_san -fsanitize=address,undefined)
  set(_depthcue_san_compile -fno-sanitize-recover=undefined)
elseif(DEPTHCUE_SANITIZE STREQUAL "thread")
  set(_depthcue_san -fsanitize=thread)
  set(_depthcue_san_compile "")
else()
  message(FATAL_ERROR "DEPTHCUE_SANITIZE: '${DEPTHCUE_SANITIZE}' is none of: address, thread")
endif()
add_compile_options(
  "$<$<COMPILE_LANGUAGE:C,CXX>:${_depthcue_san};${_depthcue_san_compile};-fno-omit-frame-pointer;-O1;-g1>")
add_link_options(${_depthcue_san})
message(STATUS "depthcue: sanitizers: ${_depthcue_san} ${_depthcue_san_compile}")
