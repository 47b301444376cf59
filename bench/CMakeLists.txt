# One folder per module benchmarked; each has its own CMakeLists.txt.
fusion_add_module_subdirectories()
