# Issue 20: the hostile-input fuzzing harness (fuzz.py, see its docstring and scripts/fuzz.sh).
# CI runs a fixed-seed short run that fails on any finding (crash, timeout, memory cap, exit 1,
# a message not one line naming the culprit, output left behind, input changed).
find_package(Python3 COMPONENTS Interpreter)
if(Python3_Interpreter_FOUND)
  add_test(NAME FuzzShortRun
    COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/fuzz.py
      --bin ${PROJECT_BINARY_DIR}/bin --source ${PROJECT_SOURCE_DIR}
      --work ${PROJECT_BINARY_DIR}/test-scratch/FuzzShortRun
      --cases 240 --seed 1 --jobs 2 --timeout 30 --mem-gb 4)
  set_tests_properties(FuzzShortRun PROPERTIES TIMEOUT 600 LABELS fuzz)
endif()
