# Sensor rendering (sim): worlds, ray casting, depth / scan / odometry / pose, log writer.
fusion_add_test(NAME test_sim_world SOURCES test_world.cpp DEPS fusion::sim)
fusion_add_test(NAME test_sim_render SOURCES test_render.cpp DEPS fusion::sim)
fusion_add_test(NAME test_sim_log SOURCES test_log_writer.cpp DEPS fusion::sim)
