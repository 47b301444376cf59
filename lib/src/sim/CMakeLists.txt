find_package(TBB REQUIRED)

# fusion::sim, the rendering: worlds, exact ray casting, depth / scan / odometry / pose, log writer,
# marker images. The experiments that drive a robot through these worlds are fusion::experiments.
set(FUSION_SIM_SOURCES
  scene.cpp
  world.cpp
  world_yaml.cpp
  depth.cpp
  scan.cpp
  motion.cpp
  log_writer.cpp
)
# Marker rendering (calibration sets): OpenCV's aruco dictionaries and calib's target layouts.
list(APPEND FUSION_SIM_SOURCES markers.cpp markers_imaging.cpp markers_set.cpp markers_lidar_set.cpp)

# depth.cpp's row kernels are written for the auto-vectoriser and cloned per ISA:
# -fno-trapping-math lets GCC if-convert their selects and -fno-math-errno inline sqrt (neither
# changes a result: only whether FP exceptions and errno are observable), -ffp-contract=off
# keeps the AVX2 / AVX-512 clones bit-identical to the baseline (no FMA contraction).
set_source_files_properties(depth.cpp PROPERTIES COMPILE_OPTIONS "-fno-trapping-math;-fno-math-errno;-ffp-contract=off")

fusion_add_module(NAME sim
  SOURCES ${FUSION_SIM_SOURCES}
  PUBLIC_DEPS fusion::io
  PRIVATE_DEPS fusion::calib TBB::tbb opencv_core opencv_aruco opencv_imgproc opencv_imgcodecs)
