# Fuzz harnesses (fuzz/README.md). The replay driver builds with any compiler and runs the
# regression inputs under ctest; the libFuzzer binary needs clang (DCMPC_FUZZ=ON, scripts/fuzz).
add_executable(fuzz_controller_replay fuzz_controller.cpp replay_main.cpp)
target_link_libraries(fuzz_controller_replay PRIVATE dcmpc::core)
if(DCMPC_FUZZ)
  add_executable(fuzz_controller fuzz_controller.cpp)
  target_link_libraries(fuzz_controller PRIVATE dcmpc::core)
  target_link_options(fuzz_controller PRIVATE -fsanitize=fuzzer)
endif()
if(BUILD_TESTING OR DCMPC_BUILD_TESTS)
  add_test(NAME fuzz_controller_regressions
           COMMAND fuzz_controller_replay ${CMAKE_CURRENT_SOURCE_DIR}/regressions/controller
                   ${CMAKE_CURRENT_SOURCE_DIR}/seeds/controller)
endif()
