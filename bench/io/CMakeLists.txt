# PNG decoding of a depth frame: io::PngReader (libdeflate fast path) against cv::imread. The frame
# is the project tests' analytic test room with D400-like noise.
fusion_add_bench(NAME bench_io_images
  SOURCES bench_images.cpp ${PROJECT_SOURCE_DIR}/tests/project/analytic_scene.cpp
  DEPS fusion::io opencv_imgcodecs)
target_include_directories(bench_io_images PRIVATE ${PROJECT_SOURCE_DIR}/tests/project)
