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
# Issue 20, items 6 and 8: hostile input (the fuzzing harness's findings) is exit 2 in one line.
fusion_add_test(NAME test_e2e_hostile_input SOURCES test_hostile_input.cpp DEPS fusion::io)
add_dependencies(test_e2e_hostile_input fusion-sim fusion-calibrate fusion-plan fusion-project fusion-rig)
if(TARGET fusion-import AND TARGET fusion-export)
  add_dependencies(test_e2e_hostile_input fusion-import fusion-export)
  target_compile_definitions(test_e2e_hostile_input PRIVATE FUSION_HAVE_BAG_TOOLS=1)
endif()
fusion_add_test(NAME test_e2e_calibrate_mistakes SOURCES test_calibrate_mistakes.cpp DEPS fusion::io TIMEOUT 300)
add_dependencies(test_e2e_calibrate_mistakes fusion-sim fusion-calibrate)
# Every command line of README.md and docs/your-robot.md, and every --help example, run as a
# reader pastes them after scripts/demo.sh (which it runs first): tests/e2e/doc_commands.py.
find_package(Python3 COMPONENTS Interpreter)
if(Python3_Interpreter_FOUND)
  add_test(NAME DocCommands
    COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/doc_commands.py
      --source ${PROJECT_SOURCE_DIR} --build ${PROJECT_BINARY_DIR}
      --work ${PROJECT_BINARY_DIR}/test-scratch/DocCommands
      README.md docs/your-robot.md)
  set_tests_properties(DocCommands PROPERTIES TIMEOUT 3600 LABELS docs)
endif()
# Issue 17, items 2 and 9: real LiDAR-only logs (the laser bag of datasets/ros, the CARMEN Intel
# lab of datasets/lidar) through fusion-project --costmap and fusion-plan.
find_package(ZLIB REQUIRED)
fusion_add_test(NAME test_e2e_lidar_logs SOURCES test_lidar_logs.cpp DEPS fusion::io yaml-cpp ZLIB::ZLIB opencv_core opencv_imgcodecs
  TIMEOUT 300)
add_dependencies(test_e2e_lidar_logs fusion-project fusion-plan)
if(TARGET fusion-import)
  add_dependencies(test_e2e_lidar_logs fusion-import)
  target_compile_definitions(test_e2e_lidar_logs PRIVATE FUSION_HAVE_BAG_TOOLS=1)
endif()
