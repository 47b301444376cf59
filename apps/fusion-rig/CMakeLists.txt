fusion_add_app(NAME fusion-rig SOURCES main.cpp DEPS fusion::io)
