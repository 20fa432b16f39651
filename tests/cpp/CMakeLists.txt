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
  test_turning
  test_double_support
  test_continuous_walk
  test_allocations
  test_baseline
  test_qp_agreement
  test_box_qp
  test_qp_backends
  test_nmpc_formulation
  test_nmpc_controller
  test_fault_injection
  test_switching_controller
)
find_package(Threads REQUIRED)
foreach(t ${DCMPC_TESTS})
  add_executable(${t} ${t}.cpp)
  target_link_libraries(${t} PRIVATE dcmpc::core GTest::gtest GTest::gtest_main)
  target_include_directories(${t} PRIVATE ${PROJECT_SOURCE_DIR}/src)  # tests may use private headers
  if(NOT MSVC)
    target_compile_options(${t} PRIVATE -Wall -Wextra)
  endif()
  gtest_discover_tests(${t} DISCOVERY_TIMEOUT 60)
endforeach()
# Every public header compiles on its own (one translation unit each, including it twice to
# check its include guard): a header that relies on what its includer included first fails here.
file(GLOB_RECURSE DCMPC_PUBLIC_HEADERS RELATIVE "${PROJECT_SOURCE_DIR}/include" "${PROJECT_SOURCE_DIR}/include/dcmpc/*.hpp")
set(DCMPC_HEADER_TUS)
foreach(h ${DCMPC_PUBLIC_HEADERS})
  string(MAKE_C_IDENTIFIER "${h}" id)
  file(CONFIGURE OUTPUT "${CMAKE_CURRENT_BINARY_DIR}/header_tus/${id}.cpp"
       CONTENT "#include \"${h}\"\n#include \"${h}\"\n")
  list(APPEND DCMPC_HEADER_TUS "${CMAKE_CURRENT_BINARY_DIR}/header_tus/${id}.cpp")
endforeach()
add_library(public_headers_compile_alone OBJECT ${DCMPC_HEADER_TUS})
target_link_libraries(public_headers_compile_alone PRIVATE dcmpc::core)
if(NOT MSVC)
  target_compile_options(public_headers_compile_alone PRIVATE -Wall -Wextra)
endif()
# What nmpc_controller.hpp brings into every includer: no solver (template or backend), no
# formulation, no ankle law (the controller's internals live behind its pimpl).
add_test(NAME nmpc_controller_header_is_lean
  COMMAND "${CMAKE_COMMAND}" -DCXX=${CMAKE_CXX_COMPILER} -DINCLUDE_DIR=${PROJECT_SOURCE_DIR}/include
          -DHEADER=dcmpc/controllers/nmpc/nmpc_controller.hpp
          "-DFORBIDDEN=/solvers/;/nmpc/formulation.hpp;/controllers/ankle.hpp"
          -P "${CMAKE_CURRENT_SOURCE_DIR}/header_closure.cmake")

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
