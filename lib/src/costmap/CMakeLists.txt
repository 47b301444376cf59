fusion_add_module(NAME costmap
  SOURCES layered_costmap.cpp distance_field.cpp map_output.cpp
  PUBLIC_DEPS fusion::io
  PRIVATE_DEPS opencv_imgproc opencv_imgcodecs)
