fusion_add_test(NAME test_costmap
  SOURCES test_layered_costmap.cpp test_distance_field.cpp test_map_output.cpp
  DEPS fusion::costmap opencv_imgcodecs yaml-cpp)
# Rendered scenes: logs written by the sim module, replayed through CostmapReplay.
if(TARGET fusion_sim)
  fusion_add_test(NAME test_costmap_sim
    SOURCES test_sim_scenes.cpp
    DEPS fusion::costmap fusion::sim)
endif()
if(TARGET fusion_sim AND TARGET fusion-project)
  add_dependencies(test_costmap_sim fusion-project)
endif()
# Ours against the costmap_2d baseline of bench_costmap (same scene, same inputs).
fusion_add_test(NAME test_costmap2d_agreement
  SOURCES test_costmap2d_agreement.cpp ${PROJECT_SOURCE_DIR}/bench/costmap/costmap2d_baseline.cpp
  DEPS fusion::costmap PkgConfig::PCL)
target_include_directories(test_costmap2d_agreement PRIVATE ${PROJECT_SOURCE_DIR}/bench/costmap)
