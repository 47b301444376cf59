# calib-detect: marker detection on a rendered 1280x720 image (ours vs cv::aruco::detectMarkers).
fusion_add_bench(NAME bench_calib_detect SOURCES bench_detect.cpp
  DEPS fusion::calib fusion::sim ${OpenCV_LIBS})
# ---- calib-solve: add your benchmark below ----
# calib-solve: calibrating 3 cameras x 200 instants (ours vs the paper's EPnP chain).
fusion_add_bench(NAME bench_calib_calibrate SOURCES bench_calibrate.cpp DEPS fusion::calib)
target_include_directories(bench_calib_calibrate PRIVATE ${PROJECT_SOURCE_DIR}/tests)
