# The stereo front end: calibration, rectification maps, our SGM's
# scalar reference, OpenCV's StereoSGBM, the run-time backend interface, and
# disparity refinement modes. docs/STEREO.md.
#
#   depthcue_stereo      OpenCV-free (builds on the GPU machine): parameters, the
#                        reference SGM (backend "reference"), the backend registry
#                        (make_stereo_matcher), calib.txt / KITTI readers, the
#                        reference remap, refinement modes.
#   depthcue_stereo_cv   OpenCV parts: FileStorage calibration, rectification maps,
#                        cv::remap, backend "opencv" (StereoSGBM).
# depthcue_stereo_all, every backend this build has (with "cuda" from cuda/stereo),
# is defined above both, in device/backends: link it to choose backends by name at
# run time.
#
# Backends register themselves from a static initialiser; the INTERFACE link
# option --undefined=<symbol> keeps that object in programs that link the static
# library (GNU ld, gold and lld).
file(GLOB DEPTHCUE_STEREO_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(depthcue_stereo STATIC ${DEPTHCUE_STEREO_SOURCES})
target_include_directories(depthcue_stereo PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(depthcue_stereo PUBLIC depthcue_sdk PRIVATE depthcue_warnings depthcue_opt)
# No FMA contraction: the bilinear remap and the sub-pixel arithmetic must give the
# GPU's bits (sgm_formulas.h rounds explicitly there).
target_compile_options(depthcue_stereo PRIVATE $<$<COMPILE_LANGUAGE:CXX>:-ffp-contract=off>)
add_library(depthcue::stereo ALIAS depthcue_stereo)

if(DEPTHCUE_HAVE_OPENCV)
  file(GLOB DEPTHCUE_STEREO_CV_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/cv/*.cpp)
  add_library(depthcue_stereo_cv STATIC ${DEPTHCUE_STEREO_CV_SOURCES})
  target_link_libraries(depthcue_stereo_cv PUBLIC depthcue_stereo ${OpenCV_LIBS}
                        PRIVATE depthcue_warnings depthcue_opt)
  target_include_directories(depthcue_stereo_cv PUBLIC ${OpenCV_INCLUDE_DIRS})
  target_link_options(depthcue_stereo_cv INTERFACE "LINKER:--undefined=depthcue_stereo_opencv_backend"
                      "LINKER:--undefined=depthcue_stereo_opencv_calibration_reader")
  add_library(depthcue::stereo_cv ALIAS depthcue_stereo_cv)
else()
  message(STATUS "depthcue: skipping depthcue_stereo_cv and the opencv stereo backend (no OpenCV)")
endif()
