# End-to-end tests that run the built tools on data.
fusion_add_test(NAME test_e2e_sim_calibration SOURCES test_sim_calibration.cpp DEPS fusion::io)
add_dependencies(test_e2e_sim_calibration fusion-sim fusion-calibrate)
fusion_add_test(NAME test_e2e_sim_lidar_calibration SOURCES test_sim_lidar_calibration.cpp DEPS fusion::io yaml-cpp)
add_dependencies(test_e2e_sim_lidar_calibration fusion-sim fusion-calibrate)
# Issue 20 item 4: no tool replaces or deletes what it did not write (every tool and form).
fusion_add_test(NAME test_e2e_output_safety SOURCES test_output_safety.cpp DEPS fusion::io)
add_dependencies(test_e2e_output_safety fusion-sim fusion-calibrate fusion-plan fusion-project)
if(TARGET fusion-import AND TARGET fusion-export)
  add_dependencies(test_e2e_output_safety fusion-import fusion-export)
  target_compile_definitions(test_e2e_output_safety PRIVATE FUSION_HAVE_BAG_TOOLS=1)
endif()
fusion_add_test(NAME test_e2e_calibrate_mistakes SOURCES test_calibrate_mistakes.cpp DEPS fusion::io TIMEOUT 300)
add_dependencies(test_e2e_calibrate_mistakes fusion-sim fusion-calibrate)
