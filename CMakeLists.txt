cmake_minimum_required(VERSION 3.18)
project(dcmpc VERSION 0.1.0 LANGUAGES CXX)

# ---------------------------------------------------------------------------
# Options
option(DCMPC_BUILD_TESTS "Build the GoogleTest unit tests and the fuzz replays (needs GTest; scripts/test turns it on)" OFF)
option(DCMPC_BUILD_EXAMPLES "Build examples/cpp_loop against this build tree" OFF)
option(DCMPC_BUILD_PYTHON "Build the nanobind Python extension" OFF)
option(DCMPC_NATIVE "Compile with -march=native (opt-in; not portable)" OFF)
option(DCMPC_SANITIZE "Build with AddressSanitizer + UndefinedBehaviorSanitizer (scripts/sanitize)" OFF)
option(DCMPC_FUZZ "Build the libFuzzer harnesses in fuzz/ (clang only; scripts/fuzz)" OFF)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

# ---------------------------------------------------------------------------
# Dependencies: Eigen from PyPI (cmeel-eigen) when a Python interpreter has it,
# otherwise any Eigen 3.4 CMake package (e.g. Debian's libeigen3-dev).
find_package(Python 3.9 COMPONENTS Interpreter)
if(Python_Interpreter_FOUND)
  execute_process(COMMAND "${Python_EXECUTABLE}" -m cmeel cmake
    OUTPUT_VARIABLE DCMPC_CMEEL_PREFIX OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET)
  if(DCMPC_CMEEL_PREFIX)
    list(PREPEND CMAKE_PREFIX_PATH "${DCMPC_CMEEL_PREFIX}")  # pinned PyPI copies win over /usr
  endif()
endif()
find_package(Eigen3 3.4 REQUIRED CONFIG)
message(STATUS "dcmpc: Eigen3 ${Eigen3_VERSION} from ${Eigen3_DIR}")
# ProxQP (header-only, PyPI: libproxsuite + cmeel-cereal + cmeel-simde) for the dense QP backend.
# Only the plain header-only target is used. proxsuite >= 0.8 (whose config the `proxsuite` Python
# wheel installs into the same cmeel prefix, overwriting libproxsuite 0.7's) loads *every*
# component when none is named, and its `parallel` components require OpenMP, which the clang fuzz
# build does not have: so ask a >= 0.8 config for the `proxsuite` component only. The 0.7 config
# has no components (naming one makes it include itself), and its version file rejects the 0.8
# request before the config is read: then it is found without components.
find_package(proxsuite 0.8 CONFIG QUIET COMPONENTS proxsuite)
if(NOT proxsuite_FOUND)
  find_package(proxsuite CONFIG REQUIRED)
endif()
if(NOT TARGET proxsuite::proxsuite)
  message(FATAL_ERROR "dcmpc: the proxsuite CMake package (${proxsuite_DIR}) defines no proxsuite::proxsuite target")
endif()
message(STATUS "dcmpc: proxsuite ${proxsuite_VERSION} (header-only target proxsuite::proxsuite) from ${proxsuite_DIR}")

# ---------------------------------------------------------------------------
# The Table I presets for C++, generated from the Python package's TOML files (one source).
if(NOT Python_Interpreter_FOUND)
  message(FATAL_ERROR "dcmpc: the C++ presets are generated from python/dcmpc/presets/*.toml with a Python "
                      "interpreter (>= 3.11, or with tomli); none found (-DPython_EXECUTABLE=...)")
endif()
file(GLOB DCMPC_PRESET_TOMLS CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/python/dcmpc/presets/*.toml")
set(DCMPC_PRESETS_CPP "${CMAKE_CURRENT_BINARY_DIR}/generated/presets_generated.cpp")
add_custom_command(OUTPUT "${DCMPC_PRESETS_CPP}"
  COMMAND "${Python_EXECUTABLE}" "${CMAKE_CURRENT_SOURCE_DIR}/cmake/generate_presets.py" "${DCMPC_PRESETS_CPP}"
          ${DCMPC_PRESET_TOMLS}
  DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/cmake/generate_presets.py" ${DCMPC_PRESET_TOMLS}
  COMMENT "Generating the C++ Table I presets from python/dcmpc/presets/*.toml" VERBATIM)

# ---------------------------------------------------------------------------
# The core library, one folder per layer (model -> pattern -> solvers -> controllers -> simulation;
# a layer includes only the layers before it). Public headers: include/dcmpc/<layer>/; private
# headers (the Riccati solver template, the NMPC's sub-QP backends) stay in src/.
add_library(dcmpc_core
  src/model/lipfm.cpp
  src/model/robot.cpp
  src/model/torso.cpp
  src/pattern/footstep_plan.cpp
  src/pattern/preview_control.cpp
  src/pattern/zmp_window.cpp
  src/pattern/dcm_reference.cpp
  src/pattern/swing_foot.cpp
  src/pattern/velocity_footsteps.cpp
  src/controllers/controller.cpp
  src/controllers/zmp_range.cpp
  src/controllers/stance_frame.cpp
  src/controllers/no_reaction.cpp
  src/controllers/ankle.cpp
  src/controllers/baseline.cpp
  src/controllers/nmpc/nmpc_parameters.cpp
  src/controllers/nmpc/formulation.cpp
  src/controllers/nmpc/stage_data.cpp
  src/controllers/nmpc/full_qp.cpp
  src/controllers/nmpc/condensed_qp.cpp
  src/controllers/nmpc/stagewise_qp.cpp
  src/controllers/nmpc/sub_qp.cpp
  src/controllers/nmpc/nmpc_controller.cpp
  src/solvers/qp.cpp
  src/solvers/box_qp.cpp
  src/solvers/proxqp_backend.cpp
  src/simulation/plant.cpp
  src/simulation/disturbance.cpp
  src/simulation/signal_log.cpp
  src/simulation/loop_settings.cpp
  src/simulation/walker.cpp
  src/simulation/walking_loop.cpp
  src/simulation/recording_controller.cpp
  src/simulation/fault_injection.cpp
  src/simulation/presets.cpp
  ${DCMPC_PRESETS_CPP}
)
add_library(dcmpc::core ALIAS dcmpc_core)
set_target_properties(dcmpc_core PROPERTIES OUTPUT_NAME dcmpc EXPORT_NAME core)
target_include_directories(dcmpc_core PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:include>)
target_link_libraries(dcmpc_core PUBLIC Eigen3::Eigen PRIVATE $<BUILD_INTERFACE:proxsuite::proxsuite>)
target_compile_features(dcmpc_core PUBLIC cxx_std_17)
if(NOT MSVC)
  target_compile_options(dcmpc_core PRIVATE -Wall -Wextra -Wpedantic)
endif()
if(DCMPC_NATIVE)
  target_compile_options(dcmpc_core PUBLIC -march=native)
endif()
if(DCMPC_SANITIZE)
  # PUBLIC: every target linking dcmpc::core (tests, fuzzers, an installed consumer) is
  # instrumented as well, so the runtimes match.
  set(DCMPC_SANITIZE_FLAGS -fsanitize=address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer -g)
  target_compile_options(dcmpc_core PUBLIC ${DCMPC_SANITIZE_FLAGS})
  target_link_options(dcmpc_core PUBLIC -fsanitize=address,undefined)
endif()
if(DCMPC_FUZZ)
  target_compile_options(dcmpc_core PUBLIC -fsanitize=fuzzer-no-link)  # coverage feedback from the core
endif()

# ---------------------------------------------------------------------------
# Python extension (built by scikit-build-core; `pip install .`)
if(DCMPC_BUILD_PYTHON)
  find_package(Python 3.9 REQUIRED COMPONENTS Interpreter Development.Module)
  execute_process(COMMAND "${Python_EXECUTABLE}" -m nanobind --cmake_dir
    OUTPUT_VARIABLE nanobind_ROOT OUTPUT_STRIP_TRAILING_WHITESPACE)
  find_package(nanobind CONFIG REQUIRED)
  nanobind_add_module(_core NOMINSIZE bindings/module.cpp bindings/bench.cpp)
  target_link_libraries(_core PRIVATE dcmpc_core ${CMAKE_DL_LIBS})
  install(TARGETS _core LIBRARY DESTINATION dcmpc)
  # Type stubs of the extension (_core.pyi) from nanobind's stubgen at build time (it imports the
  # built module), shipped beside it; python/dcmpc/py.typed marks the package as typed (PEP 561).
  nanobind_add_stub(_core_stub MODULE _core OUTPUT "${CMAKE_CURRENT_BINARY_DIR}/_core.pyi"
                    PYTHON_PATH "$<TARGET_FILE_DIR:_core>" DEPENDS _core)
  install(FILES "${CMAKE_CURRENT_BINARY_DIR}/_core.pyi" DESTINATION dcmpc)
  if(CMAKE_SYSTEM_NAME STREQUAL "Linux")
    # LD_PRELOAD heap-allocation counter for `dcmpc bench` (bindings/alloc_counter.cpp)
    add_library(dcmpc_alloc_counter SHARED bindings/alloc_counter.cpp)
    install(TARGETS dcmpc_alloc_counter LIBRARY DESTINATION dcmpc)
  endif()
endif()

# ---------------------------------------------------------------------------
# Tests (GoogleTest via CTest). Optional so that `pip install .` never needs it.
if(DCMPC_BUILD_TESTS AND NOT SKBUILD)
  find_package(GTest)
  if(GTest_FOUND)
    enable_testing()
    add_subdirectory(tests/cpp)
  else()
    message(STATUS "GTest not found: C++ unit tests are not built")
  endif()
endif()

if(DCMPC_BUILD_EXAMPLES AND NOT SKBUILD)
  add_subdirectory(examples/cpp_loop)
endif()

# Fuzz harnesses: the replay of the regression inputs runs with the tests; libFuzzer with DCMPC_FUZZ.
if((DCMPC_BUILD_TESTS AND NOT SKBUILD) OR DCMPC_FUZZ)
  add_subdirectory(fuzz)
endif()

# ---------------------------------------------------------------------------
# Install + export so that find_package(dcmpc) works (not for the wheel).
if(NOT SKBUILD)
  include(GNUInstallDirs)
  include(CMakePackageConfigHelpers)
  install(TARGETS dcmpc_core EXPORT dcmpcTargets
    ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
    LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
  install(DIRECTORY include/dcmpc DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
  install(EXPORT dcmpcTargets NAMESPACE dcmpc::
    DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/dcmpc)
  configure_package_config_file(cmake/dcmpcConfig.cmake.in
    ${CMAKE_CURRENT_BINARY_DIR}/dcmpcConfig.cmake
    INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/dcmpc)
  write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/dcmpcConfigVersion.cmake
    COMPATIBILITY SameMinorVersion)
  install(FILES ${CMAKE_CURRENT_BINARY_DIR}/dcmpcConfig.cmake
    ${CMAKE_CURRENT_BINARY_DIR}/dcmpcConfigVersion.cmake
    DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/dcmpc)
endif()
