# The closed-loop simulator driving fusion::pipeline, fusion-sim and BARN-2D regression tests.
fusion_add_test(NAME test_sim_closed_loop SOURCES test_closed_loop.cpp DEPS fusion::experiments)
fusion_add_test(NAME test_sim_barn SOURCES test_barn.cpp DEPS fusion::experiments)
# The same pipeline from a simulated run and from the replay of its log, bit for bit (issue 14).
fusion_add_test(NAME test_sim_replay SOURCES test_sim_replay.cpp DEPS fusion::experiments fusion::pipeline fusion::io)
# fusion-sim's closed-loop command line (both forms of the contract).
if(FUSION_BUILD_APPS)
  fusion_add_test(NAME test_sim_cli SOURCES test_fusion_sim_cli.cpp DEPS fusion::core fusion::io)
  add_dependencies(test_sim_cli fusion-sim)
endif()
