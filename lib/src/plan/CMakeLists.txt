fusion_add_module(NAME plan
  SOURCES grid_view.cpp footprint.cpp kinematics.cpp dwa.cpp dwa_batch.cpp global_planner.cpp navigator.cpp options_yaml.cpp costmap_map.cpp prediction.cpp
  PUBLIC_DEPS fusion::core fusion::io fusion::costmap Eigen3::Eigen
  PRIVATE_DEPS opencv_core opencv_imgproc)
# The batched roll-outs (dwa_batch.cpp) give EvaluateTrajectory's results bit for bit only
# without FMA contraction (their AVX2 / AVX-512 clones could contract).
set_source_files_properties(dwa_batch.cpp PROPERTIES COMPILE_OPTIONS "-ffp-contract=off")
