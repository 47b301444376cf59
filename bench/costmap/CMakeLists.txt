fusion_add_bench(NAME bench_costmap SOURCES bench_costmap.cpp DEPS fusion::costmap opencv_imgproc)
