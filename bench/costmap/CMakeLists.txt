# costmap2d_baseline.cpp is compiled into this benchmark and into tests/costmap's
# test_costmap2d_agreement (which checks both maps agree where they should).
fusion_add_bench(NAME bench_costmap SOURCES bench_costmap.cpp costmap2d_baseline.cpp
  DEPS fusion::costmap opencv_imgproc PkgConfig::PCL)
