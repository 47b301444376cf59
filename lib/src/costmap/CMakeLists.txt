fusion_add_module(NAME costmap
  SOURCES layered_costmap.cpp distance_field.cpp map_output.cpp replay.cpp
  PUBLIC_DEPS fusion::io fusion::project
  PRIVATE_DEPS opencv_imgproc opencv_imgcodecs)
