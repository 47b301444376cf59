# fusion::calib: target detection (owner: calib-detect) and pose estimation, camera graph,
# bundle adjustment, camera-LiDAR (owner: calib-solve).
set(FUSION_CALIB_DETECT_SOURCES
  detect.cpp
  detect_apriltag.cpp
  detect_refine.cpp
)
# ---- calib-solve: append your sources to this list ----
set(FUSION_CALIB_SOLVE_SOURCES
  pnp.cpp
  graph.cpp
  bundle.cpp
  calibrate.cpp
  lidar.cpp
  export.cpp
)
# ---- end of calib-solve's list ----
fusion_add_module(NAME calib
  SOURCES ${FUSION_CALIB_DETECT_SOURCES} ${FUSION_CALIB_SOLVE_SOURCES}
  PUBLIC_DEPS fusion::io ${OpenCV_LIBS} Ceres::ceres
  PRIVATE_DEPS PkgConfig::APRILTAG)
