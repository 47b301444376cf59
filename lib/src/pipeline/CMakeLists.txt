# fusion::pipeline: the robot's pipeline, written once (depth -> projection -> costmap -> distance
# field -> navigator), ROS-free; driven by fusion_node (through ros), the closed-loop simulator
# (experiments) and the log replays of fusion-plan and fusion-project.
fusion_add_module(NAME pipeline
  SOURCES robot_pipeline.cpp log_replay.cpp options_yaml.cpp scan_replay.cpp
  PUBLIC_DEPS fusion::io fusion::project fusion::costmap fusion::track fusion::plan opencv_core
  PRIVATE_DEPS opencv_imgcodecs Threads::Threads)
