# The row kernels of the depth projection for x86-64 (projection_kernel.hpp): each compiled with
# its instruction set, called only on a CPU that has it (checked at run time), so the library
# still runs on any x86-64. -ffp-contract=off: no FMA contraction, bit-identical to the portable path.
set(project_kernel_sources "")
if(CMAKE_SYSTEM_PROCESSOR MATCHES "^(x86_64|AMD64|amd64)$" AND CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
  set(project_kernel_sources projection_avx512.cpp projection_avx2.cpp)
  set_source_files_properties(projection_avx512.cpp PROPERTIES COMPILE_OPTIONS "-mavx512f;-mpopcnt;-ffp-contract=off")
  set_source_files_properties(projection_avx2.cpp PROPERTIES COMPILE_OPTIONS "-mavx2;-mpopcnt;-ffp-contract=off")
  set_source_files_properties(projection.cpp PROPERTIES COMPILE_DEFINITIONS "FUSION_PROJECT_X86_KERNELS=1")
endif()
fusion_add_module(NAME project
  SOURCES projection.cpp voxel.cpp fusion.cpp rig_cameras.cpp ${project_kernel_sources}
  PUBLIC_DEPS fusion::io)
# -fno-trapping-math lets GCC if-convert the selects of the per-pixel loop so that it vectorises
# (it changes no result, only whether floating-point exceptions are observable); -ffp-contract=off
# keeps the AVX-512 / AVX2 / SSE2 clones of that loop bit-identical (no FMA contraction).
set_source_files_properties(projection.cpp PROPERTIES COMPILE_OPTIONS "-fno-trapping-math;-ffp-contract=off")
