fusion_add_test(NAME test_plan_dwa
  SOURCES test_plan_dwa.cpp ${PROJECT_SOURCE_DIR}/bench/plan/naive_dwa.cpp
  DEPS fusion::plan)
target_include_directories(test_plan_dwa PRIVATE ${PROJECT_SOURCE_DIR}/bench ${PROJECT_SOURCE_DIR}/lib/src)
fusion_add_test(NAME test_plan_navigator SOURCES test_plan_navigator.cpp DEPS fusion::plan)
fusion_add_test(NAME test_plan_global SOURCES test_plan_global.cpp DEPS fusion::plan)
fusion_add_test(NAME test_plan_people SOURCES test_plan_people.cpp DEPS fusion::plan)
fusion_add_test(NAME test_plan_prediction SOURCES test_plan_prediction.cpp DEPS fusion::plan)
fusion_add_test(NAME test_plan_options SOURCES test_plan_options.cpp DEPS fusion::plan)
fusion_add_test(NAME test_plan_tool SOURCES test_plan_tool.cpp DEPS fusion::io)
add_dependencies(test_plan_tool fusion-plan)
