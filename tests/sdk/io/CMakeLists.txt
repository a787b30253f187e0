# Tests of the image-file I/O of the core SDK (sdk/core/src/io, OpenCV-free) and
# of its OpenCV part (sdk/core/src/cv, in cv/).
depthcue_add_gtest(depthcue_io_tests
  SOURCES test_file.cpp test_pfm.cpp test_pnm.cpp test_middlebury_calib.cpp test_disparity_file.cpp
  LIBS depthcue_sdk)
depthcue_add_subdirectories(cv)
