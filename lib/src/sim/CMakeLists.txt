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

fusion_add_module(NAME sim
  SOURCES ${FUSION_SIM_SOURCES}
  PUBLIC_DEPS fusion::io
  PRIVATE_DEPS TBB::tbb opencv_core)
