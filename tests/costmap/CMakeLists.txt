fusion_add_test(NAME test_costmap
  SOURCES test_layered_costmap.cpp test_distance_field.cpp test_map_output.cpp
  DEPS fusion::costmap opencv_imgcodecs yaml-cpp)
# Ours against the costmap_2d baseline of bench_costmap (same scene, same inputs).
fusion_add_test(NAME test_costmap2d_agreement
  SOURCES test_costmap2d_agreement.cpp ${PROJECT_SOURCE_DIR}/bench/costmap/costmap2d_baseline.cpp
  DEPS fusion::costmap PkgConfig::PCL)
target_include_directories(test_costmap2d_agreement PRIVATE ${PROJECT_SOURCE_DIR}/bench/costmap)
