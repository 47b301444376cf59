# The robot pipeline's tick (BM_Live*: the names the README and bench/README cite).
fusion_add_bench(NAME bench_ros_live
  SOURCES bench_robot_pipeline.cpp
  DEPS fusion::pipeline fusion::sim TBB::tbb)
