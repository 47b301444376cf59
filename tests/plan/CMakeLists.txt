fusion_add_test(NAME test_plan_dwa
  SOURCES test_plan_dwa.cpp ${PROJECT_SOURCE_DIR}/bench/plan/naive_dwa.cpp
  DEPS fusion::plan)
target_include_directories(test_plan_dwa PRIVATE ${PROJECT_SOURCE_DIR}/bench)
