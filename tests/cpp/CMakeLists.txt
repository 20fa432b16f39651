include(GoogleTest)
set(DCMPC_TESTS
  test_lipfm
  test_torso
  test_footstep_plan
  test_preview_control
  test_dcm_reference
  test_controllers
  test_walking_loop
)
foreach(t ${DCMPC_TESTS})
  add_executable(${t} ${t}.cpp)
  target_link_libraries(${t} PRIVATE dcmpc::core GTest::gtest GTest::gtest_main)
  gtest_discover_tests(${t} DISCOVERY_TIMEOUT 60)
endforeach()
