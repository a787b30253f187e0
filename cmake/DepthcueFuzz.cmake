# DEPTHCUE_FUZZ: a build for the libFuzzer targets of tests/fuzz (docs/FUZZING.md).
# Every C/C++ target of such a build is compiled with coverage instrumentation for
# libFuzzer and with AddressSanitizer and UndefinedBehaviorSanitizer, so that the
# libraries under test report what the fuzzer reaches and every bad access or
# undefined operation aborts (-fno-sanitize-recover: libFuzzer sees it as a crash).
# Only the fuzz executables link libFuzzer's main (depthcue_add_fuzzer, tests/fuzz).
# Build only the target depthcue_fuzzers in such a build dir: the rest of the
# project builds too, but slowly, and is not what it is for.
if(NOT DEPTHCUE_FUZZ)
  return()
endif()
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "DEPTHCUE_FUZZ needs clang (libFuzzer): configure with CC=clang CXX=clang++ "
                      "(Debian: clang and libclang-rt-14-dev, see tools/setup.sh)")
endif()
if(DEPTHCUE_HAVE_CUDA)
  message(FATAL_ERROR "DEPTHCUE_FUZZ: configure the fuzz build with -DDEPTHCUE_CUDA=OFF (nvcc takes no sanitizer flags)")
endif()
set(DEPTHCUE_FUZZ_FLAGS -fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=all
                        -fno-omit-frame-pointer)
add_compile_options("$<$<COMPILE_LANGUAGE:C,CXX>:${DEPTHCUE_FUZZ_FLAGS}>")
add_link_options(-fsanitize=address,undefined)
