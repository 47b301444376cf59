# fusion-sim: the closed-loop simulator (issue 8).
fusion_add_app(NAME fusion-sim SOURCES main.cpp calibration_cmds.cpp DEPS fusion::experiments fusion::pipeline opencv_core)
