# End-to-end tests that run the built tools on data.
fusion_add_test(NAME test_e2e_sim_calibration SOURCES test_sim_calibration.cpp DEPS fusion::io)
add_dependencies(test_e2e_sim_calibration fusion-sim fusion-calibrate)
fusion_add_test(NAME test_e2e_sim_lidar_calibration SOURCES test_sim_lidar_calibration.cpp DEPS fusion::io yaml-cpp)
add_dependencies(test_e2e_sim_lidar_calibration fusion-sim fusion-calibrate)
