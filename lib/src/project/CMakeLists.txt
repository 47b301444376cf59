fusion_add_module(NAME project
  SOURCES projection.cpp voxel.cpp fusion.cpp rig_cameras.cpp
  PUBLIC_DEPS fusion::io)
