# A downstream project that uses an installed dcmpc through find_package (run by run.sh).
cmake_minimum_required(VERSION 3.18)
project(dcmpc_consumer LANGUAGES CXX)

# Never pick up a build tree through the user package registry: only CMAKE_PREFIX_PATH counts.
set(CMAKE_FIND_USE_PACKAGE_REGISTRY OFF)
find_package(dcmpc REQUIRED)
message(STATUS "dcmpc ${dcmpc_VERSION} from ${dcmpc_DIR}")
if(DEFINED DCMPC_EXPECTED_PREFIX)
  file(REAL_PATH "${DCMPC_EXPECTED_PREFIX}" _expected)
  file(REAL_PATH "${dcmpc_DIR}" _found)
  string(FIND "${_found}" "${_expected}/" _pos)
  if(NOT _pos EQUAL 0)
    message(FATAL_ERROR "dcmpc was found at ${_found}, not in the installed prefix ${_expected}")
  endif()
endif()
if(NOT TARGET dcmpc::core)
  message(FATAL_ERROR "the dcmpc package does not define dcmpc::core")
endif()

add_executable(dcmpc_consumer main.cpp)
target_link_libraries(dcmpc_consumer PRIVATE dcmpc::core)  # C++17 and Eigen come with the target
