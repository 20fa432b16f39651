include(GoogleTest)
set(DCMPC_TESTS
  test_lipfm
  test_torso
  test_footstep_plan
  test_preview_control
  test_dcm_reference
  test_controllers
  test_walking_loop
  test_verdict
  test_walker
  test_allocations
  test_baseline
  test_qp_agreement
  test_box_qp
  test_qp_backends
  test_nmpc_formulation
  test_nmpc_controller
  test_fault_injection
)
find_package(Threads REQUIRED)
foreach(t ${DCMPC_TESTS})
  add_executable(${t} ${t}.cpp)
  target_link_libraries(${t} PRIVATE dcmpc::core GTest::gtest GTest::gtest_main)
  if(NOT MSVC)
    target_compile_options(${t} PRIVATE -Wall -Wextra)
  endif()
  gtest_discover_tests(${t} DISCOVERY_TIMEOUT 60)
endforeach()
# The counter's self-test starts a thread.
target_link_libraries(test_allocations PRIVATE Threads::Threads)

# Downstream use of the installed package: install this build to a temporary prefix, configure
# and build tests/consumer against it with find_package(dcmpc), run it.
if(UNIX)
  add_test(NAME consumer_find_package
    COMMAND "${CMAKE_CURRENT_SOURCE_DIR}/../consumer/run.sh" "${CMAKE_BINARY_DIR}" "${Python_EXECUTABLE}")
  set_tests_properties(consumer_find_package PROPERTIES TIMEOUT 300 LABELS "install"
    ENVIRONMENT "CMAKE_COMMAND=${CMAKE_COMMAND}")
endif()
