# depthcue_sdk: the core both sides link, free of OpenCV and protobuf so that it
# builds on the GPU machine: image types, parameters and their validation, the
# per-pixel formulas, the CPU reference pipeline, small image file I/O.
file(GLOB_RECURSE DEPTHCUE_SDK_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
list(FILTER DEPTHCUE_SDK_SOURCES EXCLUDE REGEX "/src/cv/")
add_library(depthcue_sdk STATIC ${DEPTHCUE_SDK_SOURCES})
target_include_directories(depthcue_sdk PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
                                           $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
# (The compile flags as BUILD_INTERFACE: the installed static library records its
# private dependencies, and these are flags of this build only.)
target_link_libraries(depthcue_sdk PUBLIC Threads::Threads
                                   PRIVATE $<BUILD_INTERFACE:depthcue_warnings> $<BUILD_INTERFACE:depthcue_opt>)
if(OpenMP_CXX_FOUND)
  # Installed, OpenMP::OpenMP_CXX where the consumer has it: the package finds it
  # for a project with C++ (depthcueConfig.cmake), and a C project, which cannot
  # link the core, does not need it.
  target_link_libraries(depthcue_sdk PUBLIC $<BUILD_INTERFACE:OpenMP::OpenMP_CXX>
                                            $<INSTALL_INTERFACE:$<TARGET_NAME_IF_EXISTS:OpenMP::OpenMP_CXX>>)
endif()
add_library(depthcue::sdk ALIAS depthcue_sdk)
# depthcue/version.h: the project version (version.h.in), generated into the build
# tree; every library and program reaches it through depthcue_sdk.
configure_file(version.h.in ${PROJECT_BINARY_DIR}/generated/include/depthcue/version.h @ONLY)
target_include_directories(depthcue_sdk PUBLIC $<BUILD_INTERFACE:${PROJECT_BINARY_DIR}/generated/include>)
# Installed as depthcue::core (libdepthcue_core.a, component host-dev) with its
# headers and depthcue/version.h; the OpenCV-based I/O (io/cv, depthcue_sdk_cv) is not.
set_target_properties(depthcue_sdk PROPERTIES OUTPUT_NAME depthcue_core EXPORT_NAME core)
install(TARGETS depthcue_sdk EXPORT depthcueTargets ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR} COMPONENT host-dev)
install(DIRECTORY include/depthcue DESTINATION ${CMAKE_INSTALL_INCLUDEDIR} COMPONENT host-dev
        FILES_MATCHING PATTERN "*.h" PATTERN "cv" EXCLUDE)
install(FILES ${PROJECT_BINARY_DIR}/generated/include/depthcue/version.h
        DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/depthcue COMPONENT host-dev)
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
