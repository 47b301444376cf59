# fusion-project: depth cameras onto the LiDAR scan plane; with --costmap the log replayed
# through the robot's pipeline (costmap_output.cpp).
fusion_add_app(NAME fusion-project SOURCES main.cpp costmap_output.cpp figures.cpp
  DEPS fusion::project fusion::pipeline fusion::track fusion::costmap Threads::Threads opencv_imgproc opencv_imgcodecs)
