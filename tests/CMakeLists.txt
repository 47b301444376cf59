# Unit tests per module (tests/<module>/) and end-to-end tests of the tools (tests/e2e/).
include(GoogleTest)
fusion_add_module_subdirectories()
