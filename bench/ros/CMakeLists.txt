fusion_add_bench(NAME bench_ros_live
  SOURCES bench_live.cpp
  DEPS fusion::ros fusion::sim TBB::tbb)
