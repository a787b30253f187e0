# depthcue_sdk: the core both sides link, free of OpenCV and protobuf so that it
# builds on the GPU machine: image types, parameters and their validation, the
# per-pixel formulas, the CPU reference pipeline, small image file I/O.
file(GLOB_RECURSE DEPTHCUE_SDK_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
list(FILTER DEPTHCUE_SDK_SOURCES EXCLUDE REGEX "/src/cv/")
add_library(depthcue_sdk STATIC ${DEPTHCUE_SDK_SOURCES})
target_include_directories(depthcue_sdk PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(depthcue_sdk PUBLIC Threads::Threads PRIVATE depthcue_warnings depthcue_opt)
if(OpenMP_CXX_FOUND)
  target_link_libraries(depthcue_sdk PUBLIC OpenMP::OpenMP_CXX)
endif()
add_library(depthcue::sdk ALIAS depthcue_sdk)
# depthcue/version.h: the project version (version.h.in), generated into the build
# tree; every library and program reaches it through depthcue_sdk.
configure_file(version.h.in ${PROJECT_BINARY_DIR}/generated/include/depthcue/version.h @ONLY)
target_include_directories(depthcue_sdk PUBLIC $<BUILD_INTERFACE:${PROJECT_BINARY_DIR}/generated/include>)
# The temporal filter gives the CUDA kernel's bits: no floating-point contraction
# (temporal_filter_formulas.h).
set_source_files_properties(src/temporal_filter.cpp PROPERTIES COMPILE_OPTIONS -ffp-contract=off)

# depthcue_sdk_cv: the parts that use OpenCV (PNG/JPEG I/O, calibration files).
file(GLOB_RECURSE DEPTHCUE_SDK_CV_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/cv/*.cpp)
if(DEPTHCUE_HAVE_OPENCV AND DEPTHCUE_SDK_CV_SOURCES)
  add_library(depthcue_sdk_cv STATIC ${DEPTHCUE_SDK_CV_SOURCES})
  target_link_libraries(depthcue_sdk_cv PUBLIC depthcue_sdk ${OpenCV_LIBS} PRIVATE depthcue_warnings depthcue_opt)
  target_include_directories(depthcue_sdk_cv PUBLIC ${OpenCV_INCLUDE_DIRS})
  add_library(depthcue::sdk_cv ALIAS depthcue_sdk_cv)
endif()
