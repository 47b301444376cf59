fusion_add_test(NAME test_costmap
  SOURCES test_layered_costmap.cpp test_distance_field.cpp test_map_output.cpp
  DEPS fusion::costmap opencv_imgcodecs yaml-cpp)
