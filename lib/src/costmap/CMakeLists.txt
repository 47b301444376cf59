fusion_add_module(NAME costmap
  SOURCES layered_costmap.cpp distance_field.cpp
  PUBLIC_DEPS fusion::io
  PRIVATE_DEPS opencv_imgproc)
