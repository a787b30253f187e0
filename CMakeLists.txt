cmake_minimum_required(VERSION 3.22)
project(depthcue VERSION 0.1.0 LANGUAGES C CXX)

# ---------------------------------------------------------------------------
# Options. Optional components are detected, not required: a component whose
# dependencies are missing is skipped with a message, never a configure error,
# unless its option is set to ON explicitly (then it is required).
# ---------------------------------------------------------------------------
set(DEPTHCUE_CUDA "AUTO" CACHE STRING "Build the CUDA backend: AUTO (if nvcc is found), ON, OFF")
set(DEPTHCUE_OPENCV "AUTO" CACHE STRING "Build the OpenCV-based parts (image I/O, SGBM, tools): AUTO, ON, OFF")
option(DEPTHCUE_TESTS "Build the tests" ON)
option(DEPTHCUE_BENCHMARKS "Build the benchmarks" ON)
option(DEPTHCUE_WERROR "Treat warnings as errors" OFF)
option(DEPTHCUE_FUZZ "Build the libFuzzer targets (tests/fuzz; clang only): every target of the build gets coverage instrumentation, ASan and UBSan" OFF)
set(DEPTHCUE_CUDA_ARCHITECTURES "87;90" CACHE STRING "CUDA architectures (Jetson Orin = 87, H100 = 90)")
set(DEPTHCUE_GTEST_SOURCE_DIR "" CACHE PATH "GoogleTest source tree to build when no installed GTest is found (the GPU machine)")

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
list(APPEND CMAKE_MODULE_PATH ${CMAKE_CURRENT_SOURCE_DIR}/cmake)

include(DepthcueOptions)   # warnings, helpers (depthcue_add_subdirectories)
include(DepthcueDeps)      # finds OpenCV, protobuf, Aravis, ... and CUDA
include(DepthcueFuzz)      # DEPTHCUE_FUZZ: instrumentation flags for every target
include(DepthcueSanitizers) # DEPTHCUE_SANITIZE: ASan + UBSan or TSan for every target
include(DepthcueCross)     # cross builds: the tests run through the emulator (label qemu)
include(DepthcueInstallDirs) # GNUInstallDirs, depthcue_install_rpath

if(DEPTHCUE_TESTS)
  enable_testing()
endif()

# The layers, in dependency order: each folder uses only the ones before it
# (docs/ARCHITECTURE.md). device/ and host/ never use each other; tools/ and tests/
# may use everything.
add_subdirectory(proto)   # the control protocol's schema (depthcue_proto)
add_subdirectory(sdk)     # the core both sides link, and every interface with its CPU backend
if(DEPTHCUE_HAVE_CUDA)
  add_subdirectory(cuda)  # the GPU backends
endif()
add_subdirectory(device)  # the device service depthcued, and the composition root of the backends
add_subdirectory(host)    # the host SDK
add_subdirectory(tools)
if(DEPTHCUE_TESTS)
  add_subdirectory(tests)
endif()

# The CMake package (find_package(depthcue)), its version file and the C ABI's
# pkg-config file, after every folder has added its install() rules.
include(DepthcueInstall)
# The Debian packages (cpack -G DEB, tools/package.sh): one per install component.
include(Packaging)
message(STATUS "depthcue: CUDA=${DEPTHCUE_HAVE_CUDA} OpenCV=${DEPTHCUE_HAVE_OPENCV} "
               "protobuf=${DEPTHCUE_HAVE_PROTOBUF} Aravis=${DEPTHCUE_HAVE_ARAVIS} "
               "libusb=${DEPTHCUE_HAVE_LIBUSB} GTest=${DEPTHCUE_HAVE_GTEST} "
               "benchmark=${DEPTHCUE_HAVE_BENCHMARK}")
