fusion_add_test(NAME test_core SOURCES test_core.cpp DEPS fusion::core)
# The distortion models against OpenCV's projectPoints / undistortPointsIter (the reference).
fusion_add_test(NAME test_core_camera_opencv SOURCES test_camera_opencv.cpp DEPS fusion::core opencv_calib3d)
