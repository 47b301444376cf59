fusion_add_app(NAME fusion-calibrate SOURCES main.cpp DEPS fusion::calib)
