# fusion-sim: the closed-loop simulator (issue 8).
fusion_add_app(NAME fusion-sim SOURCES main.cpp DEPS fusion::sim opencv_core)
