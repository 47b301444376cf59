find_package(TBB REQUIRED)

# Sensor rendering (sim): worlds, exact ray casting, depth / scan / odometry / pose, log writer.
set(FUSION_SIM_SOURCES
  scene.cpp
  world.cpp
  world_yaml.cpp
  depth.cpp
  scan.cpp
  motion.cpp
  log_writer.cpp
)
# marker rendering sources (calib-detect):
list(APPEND FUSION_SIM_SOURCES markers.cpp markers_set.cpp markers_lidar_set.cpp)

# depth.cpp's row kernels are written for the auto-vectoriser and cloned per ISA:
# -fno-trapping-math lets GCC if-convert their selects and -fno-math-errno inline sqrt (neither
# changes a result: only whether FP exceptions and errno are observable), -ffp-contract=off
# keeps the AVX2 / AVX-512 clones bit-identical to the baseline (no FMA contraction).
set_source_files_properties(depth.cpp PROPERTIES COMPILE_OPTIONS "-fno-trapping-math;-fno-math-errno;-ffp-contract=off")

fusion_add_module(NAME sim
  SOURCES ${FUSION_SIM_SOURCES}
  PUBLIC_DEPS fusion::io
  PRIVATE_DEPS TBB::tbb opencv_core)
# marker rendering (calib-detect): OpenCV aruco dictionaries and the calib target layouts.
target_link_libraries(fusion_sim PRIVATE fusion::calib opencv_aruco opencv_imgproc)
# closed loop (simloop): closed-loop simulator, scenarios, evaluation and BARN-2D (issue 8).
target_sources(fusion_sim PRIVATE closed_loop.cpp closed_loop_output.cpp evaluation.cpp scenario.cpp barn.cpp)
target_link_libraries(fusion_sim PUBLIC fusion::project fusion::costmap fusion::plan PRIVATE opencv_imgproc)
