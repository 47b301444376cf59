# calib-detect: marker detection on a rendered 1280x720 image (ours vs cv::aruco::detectMarkers).
fusion_add_bench(NAME bench_calib_detect SOURCES bench_detect.cpp
  DEPS fusion::calib fusion::sim ${OpenCV_LIBS})
# ---- calib-solve: add your benchmark below ----
