fusion_add_module(NAME project
  SOURCES projection.cpp voxel.cpp fusion.cpp rig_cameras.cpp
  PUBLIC_DEPS fusion::io)
# -fno-trapping-math lets GCC if-convert the selects of the per-pixel loop so that it vectorises
# (it changes no result, only whether floating-point exceptions are observable); -ffp-contract=off
# keeps the AVX-512 / AVX2 / SSE2 clones of that loop bit-identical (no FMA contraction).
set_source_files_properties(projection.cpp PROPERTIES COMPILE_OPTIONS "-fno-trapping-math;-ffp-contract=off")
