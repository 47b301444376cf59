fusion_add_test(NAME test_track
  SOURCES test_track.cpp
  DEPS fusion::track)
target_include_directories(test_track PRIVATE ${PROJECT_SOURCE_DIR}/lib/src)
# Rendered runs with walking people, scored against the world's truth.
if(TARGET fusion_sim)
  fusion_add_test(NAME test_track_sim
    SOURCES test_track_sim.cpp
    DEPS fusion::track fusion::sim)
endif()
# The real laser bag of people walking past (datasets/ros/), imported with fusion-import (ROS).
if(TARGET fusion-import)
  fusion_add_test(NAME test_track_bag
    SOURCES test_track_bag.cpp
    DEPS fusion::track)
  add_dependencies(test_track_bag fusion-import)
endif()
