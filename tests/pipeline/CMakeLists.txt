# The robot's pipeline (what fusion_node, the simulator and the replays drive).
fusion_add_test(NAME test_pipeline SOURCES test_robot_pipeline.cpp DEPS fusion::pipeline ${OpenCV_LIBS})
# Rendered scenes (logs written by the sim module) replayed through the pipeline.
fusion_add_test(NAME test_pipeline_scenes SOURCES test_log_replay_scenes.cpp DEPS fusion::pipeline fusion::sim)
if(TARGET fusion-project)
  add_dependencies(test_pipeline_scenes fusion-project)
endif()
# People: a rendered person tracked, cleared from the layers, handed to the navigator.
fusion_add_test(NAME test_pipeline_people SOURCES test_pipeline_people.cpp DEPS fusion::pipeline fusion::sim)
# The robot's options file: the planner's and the tracker's sections.
fusion_add_test(NAME test_pipeline_options SOURCES test_options_yaml.cpp DEPS fusion::pipeline)
