# Tests of the stereo front end, mirroring sdk/stereo and cuda/stereo.
#   depthcue_stereo_tests      OpenCV-free: parameters, the reference SGM, the
#                              calib.txt / KITTI readers, the backend registry,
#                              the reference remap, refinement, the error
#                              measures (metrics.h). Run everywhere.
#   depthcue_stereo_cv_tests   FileStorage calibration, rectification maps,
#                              cv::remap, the opencv backend (needs OpenCV).
#   depthcue_stereo_gpu_tests  label gpu: exact CPU-reference vs CUDA parity of
#                              every stage; skips without a GPU.
#   depthcue_sm_partition_tests label gpu: SmPartition (green-context SM
#                              partitions, depthcue-bench --sms); skips without
#                              a GPU or where the driver refuses green contexts.
depthcue_add_gtest(depthcue_stereo_tests
  SOURCES test_sgm_params.cpp test_sgm_reference.cpp test_calibration.cpp test_stereo_matcher.cpp
          test_remap_reference.cpp test_refine.cpp test_metrics.cpp
  LIBS depthcue_stereo_all)
# read_calibration_file (the FileStorage case only where OpenCV is in the build).
depthcue_add_gtest(depthcue_calibration_file_tests
  SOURCES test_calibration_file.cpp
  LIBS depthcue_stereo_all)
if(TARGET depthcue_calibration_file_tests AND TARGET depthcue_stereo_cv)
  # The FileStorage case writes its file with OpenCV (write_opencv_calibration).
  target_compile_definitions(depthcue_calibration_file_tests PRIVATE DEPTHCUE_TEST_WITH_OPENCV=1)
endif()
if(TARGET depthcue_stereo_cv)
  depthcue_add_gtest(depthcue_stereo_cv_tests
    SOURCES test_stereo_cv.cpp
    LIBS depthcue_stereo_all)
endif()
if(DEPTHCUE_HAVE_CUDA)
  depthcue_add_gtest(depthcue_stereo_gpu_tests
    SOURCES test_gpu_parity.cpp
    LIBS depthcue_stereo_all depthcue_cuda_stereo CUDA::cudart
    LABELS gpu)
  # sm_probe.cu: a kernel noting the SMs a launch runs on.
  depthcue_add_gtest(depthcue_sm_partition_tests
    SOURCES test_sm_partition.cpp sm_probe.cu
    LIBS depthcue_stereo_all depthcue_cuda_stereo CUDA::cudart
    LABELS gpu)
endif()
