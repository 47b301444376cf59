# Sensor rendering (sim): worlds, ray casting, depth / scan / odometry / pose, log writer.
fusion_add_test(NAME test_sim_world SOURCES test_world.cpp DEPS fusion::sim)
fusion_add_test(NAME test_sim_render SOURCES test_render.cpp DEPS fusion::sim TBB::tbb)
fusion_add_test(NAME test_sim_log SOURCES test_log_writer.cpp DEPS fusion::sim opencv_core)

# closed loop (simloop): closed-loop simulator, fusion-sim and BARN-2D regression tests (issue 8).
fusion_add_test(NAME test_sim_closed_loop SOURCES test_closed_loop.cpp DEPS fusion::sim)
