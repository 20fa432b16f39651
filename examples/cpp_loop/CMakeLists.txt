# A C++ program that runs the dcmpc NMPC in its own 1 kHz loop around its own plant.
# Standalone against an installed dcmpc (README, "Using the C++ core from another CMake project"):
#   cmake -S examples/cpp_loop -B build/cpp_loop -DCMAKE_PREFIX_PATH=/path/to/dcmpc/prefix
# or inside the dcmpc build with -DDCMPC_BUILD_EXAMPLES=ON.
cmake_minimum_required(VERSION 3.18)
project(dcmpc_cpp_loop LANGUAGES CXX)

if(NOT TARGET dcmpc::core)
  find_package(dcmpc 0.1 REQUIRED)  # brings Eigen3 the way the library found it
endif()
add_executable(cpp_loop main.cpp)
target_link_libraries(cpp_loop PRIVATE dcmpc::core)  # C++17 and Eigen come with the target
