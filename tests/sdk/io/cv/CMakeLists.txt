# Tests of the OpenCV part of the image I/O (target depthcue_sdk_cv).
if(TARGET depthcue_sdk_cv)
  depthcue_add_gtest(depthcue_io_cv_tests
    SOURCES test_image_file.cpp test_disparity_png.cpp test_disparity_preview.cpp
            test_compare_image.cpp
    LIBS depthcue_sdk_cv)
endif()
