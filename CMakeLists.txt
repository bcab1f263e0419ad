cmake_minimum_required(VERSION 3.18)
# The version lives in pyproject.toml only; scikit-build-core passes it, a plain CMake build reads it.
if(DEFINED SKBUILD_PROJECT_VERSION)
  set(PDCAL_VERSION_STRING ${SKBUILD_PROJECT_VERSION})
else()
  file(STRINGS ${CMAKE_CURRENT_SOURCE_DIR}/pyproject.toml _pdcal_version_line REGEX "^version = \"[0-9.]+\"")
  string(REGEX MATCH "[0-9]+\\.[0-9]+\\.[0-9]+" PDCAL_VERSION_STRING "${_pdcal_version_line}")
endif()
project(pdcal VERSION ${PDCAL_VERSION_STRING} LANGUAGES CXX)

# ccache, when the machine has it and no launcher is set: a second clone or a rebuild compiles only
# what changed (CCACHE_DISABLE=1 turns it off, for a cold build).
if(NOT CMAKE_CXX_COMPILER_LAUNCHER AND NOT DEFINED ENV{CMAKE_CXX_COMPILER_LAUNCHER})
  find_program(PDCAL_CCACHE ccache)
  if(PDCAL_CCACHE)
    # the sloppiness lets ccache cache the sources compiled with the precompiled headers below
    set(CMAKE_CXX_COMPILER_LAUNCHER env CCACHE_SLOPPINESS=pch_defines,time_macros,include_file_mtime,include_file_ctime
        ${PDCAL_CCACHE})
    set(CMAKE_C_COMPILER_LAUNCHER ${PDCAL_CCACHE})
  endif()
endif()

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "" FORCE)
endif()

# The Python package's build (scikit-build-core) builds the module and pdcal_cpp; the tests and
# benchmarks only when asked (-DPDCAL_BUILD_TESTS=ON): `make` shares that build tree with ctest.
if(DEFINED SKBUILD)
  set(_pdcal_default_extras OFF)
else()
  set(_pdcal_default_extras ON)
endif()
option(PDCAL_BUILD_TESTS "Build the GoogleTest suite" ${_pdcal_default_extras})
option(PDCAL_BUILD_PYTHON "Build the pybind11 module" OFF)
option(PDCAL_BUILD_BENCH "Build the benchmarks" ${_pdcal_default_extras})
if(DEFINED SKBUILD)
  set(PDCAL_BUILD_PYTHON ON)
endif()
# The C++ package (find_package(pdcal): libraries, headers, pdcal_cpp, CMake files) is the
# install component `dev`: a plain `cmake --install` installs it; in the Python package's tree it
# is left out of the wheel and installed only on request (`--component dev`).
if(DEFINED SKBUILD)
  set(PDCAL_DEV_INSTALL COMPONENT dev EXCLUDE_FROM_ALL)
else()
  set(PDCAL_DEV_INSTALL COMPONENT dev)
endif()

include(GNUInstallDirs)
include(CMakePackageConfigHelpers)

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(Ceres REQUIRED)
find_package(Threads REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(CLI11 REQUIRED)
# The mechanism descriptions (docs/mechanisms.md): URDF through urdfdom, the closures through yaml-cpp.
find_package(urdfdom REQUIRED)
find_package(yaml-cpp REQUIRED)

set(PDCAL_WARNINGS -Wall -Wextra -Wpedantic -Wshadow -Wno-unused-parameter)

# ---- sanitizers and fuzzing (docs/fuzzing.md) ---------------------------------
# PDCAL_SANITIZE: everything built with ASan + UBSan (gcc or clang).
# PDCAL_FUZZ: the same, with fuzzer coverage, and the libFuzzer targets of tests/fuzz (clang only).
# `make test-asan` and `make fuzz` share one such build, build/sanitize (PDCAL_FUZZ, -O1).
option(PDCAL_SANITIZE "Build everything with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(PDCAL_FUZZ "Build the libFuzzer targets of tests/fuzz (clang)" OFF)
if(PDCAL_SANITIZE OR PDCAL_FUZZ)
  # UBSan without its pointer-overflow and object-size checks: ASan checks every access against
  # its object's bounds already, and these two made a quarter of the build's compile time
  # (calib/covariance.cpp: 35.6 s with them, 26.4 s without, 19.6 s with ASan alone).
  set(PDCAL_SANITIZER_FLAGS -fsanitize=address,undefined -fno-sanitize=pointer-overflow,object-size
      -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_compile_options(${PDCAL_SANITIZER_FLAGS} -g1)
  add_link_options(-fsanitize=address,undefined)
endif()
if(PDCAL_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    message(FATAL_ERROR "PDCAL_FUZZ needs clang (libFuzzer): -DCMAKE_CXX_COMPILER=clang++")
  endif()
endif()

# ---- the engine: two static, position-independent libraries -------------------
# pdcal_runtime (pdcal::runtime): what a controller links. Mechanism, kinematics, the paper's
# error model, the calibration file and the compensator, and the same for a described mechanism;
# Eigen, a JSON reader, urdfdom and yaml-cpp, no Ceres.
set(PDCAL_RUNTIME_SOURCES
  cpp/core/common.cpp
  cpp/core/random.cpp
  cpp/core/rotation.cpp
  cpp/core/json.cpp
  cpp/model/mechanism.cpp
  cpp/model/kinematics.cpp
  cpp/model/errormodel.cpp
  cpp/calib/calibration.cpp
  cpp/comp/compensation.cpp
  cpp/calib/second_stage.cpp
  cpp/calib/described_second_stage.cpp
  # described mechanisms (docs/mechanisms.md): the description (urdfdom, yaml-cpp, sha256 for the
  # calibration's fingerprint), its kinematics and errors, its calibration file and compensator
  cpp/core/sha256.cpp
  cpp/core/decompositions.cpp
  cpp/model/description.cpp
  cpp/model/description_checks.cpp
  cpp/model/described_kinematics.cpp
  cpp/model/described_errors.cpp
  cpp/calib/described_calibration.cpp
  cpp/comp/described_compensation.cpp)
# pdcal (pdcal::pdcal): everything else, on Ceres.
set(PDCAL_SOURCES
  cpp/core/table.cpp
  cpp/model/errormodel_exact.cpp
  cpp/model/validation.cpp
  cpp/model/grid_sampling.cpp
  cpp/model/described_workspace.cpp
  cpp/model/described_validation.cpp
  cpp/calib/identifiability.cpp
  cpp/calib/described_identifiability.cpp
  cpp/calib/described_measurement.cpp
  cpp/calib/described_bundle.cpp
  cpp/calib/described_identification.cpp
  cpp/calib/csv_fields.cpp
  cpp/calib/measurement.cpp
  cpp/calib/problem.cpp
  cpp/calib/gauge.cpp
  cpp/calib/covariance.cpp
  cpp/calib/residuals.cpp
  cpp/calib/paper_linear.cpp
  cpp/calib/linear.cpp
  cpp/calib/bundle.cpp
  cpp/calib/variance.cpp
  cpp/calib/outliers.cpp
  cpp/calib/drift.cpp
  cpp/calib/import_points.cpp
  cpp/calib/tracker_exports.cpp
  cpp/calib/prior.cpp
  cpp/calib/tolerances.cpp
  cpp/calib/noise.cpp
  cpp/calib/identification.cpp
  cpp/plan/indices.cpp
  cpp/plan/incremental.cpp
  cpp/plan/bounds.cpp
  cpp/plan/exact_pass.cpp
  cpp/plan/lazy_greedy.cpp
  cpp/plan/search.cpp
  cpp/plan/planning.cpp
  cpp/plan/design.cpp
  cpp/plan/gain_state.cpp
  cpp/plan/relaxation.cpp
  cpp/plan/design_model.cpp
  cpp/plan/tour.cpp
  cpp/plan/plan_measurements.cpp
  cpp/plan/plan_files.cpp
  cpp/plan/described_plan.cpp
  cpp/plan/described_plan_files.cpp
  cpp/sim/simulation.cpp
  cpp/sim/described_simulation.cpp
  cpp/sim/described_study.cpp
  cpp/sim/compensation_check.cpp
  cpp/sim/nongeometric.cpp
  cpp/sim/second_stage_study.cpp
  cpp/calib/second_stage_fit.cpp
  cpp/calib/second_stage_cv.cpp
  cpp/calib/described_second_stage_fit.cpp
  cpp/plan/space_filling.cpp
  cpp/app/commands.cpp
  cpp/app/commands_model.cpp
  cpp/app/commands_campaign.cpp
  cpp/app/commands_described.cpp
  cpp/app/commands_import.cpp
  cpp/app/commands_identify.cpp
  cpp/app/commands_plan.cpp
  cpp/app/commands_described_plan.cpp
  cpp/app/commands_second_stage.cpp)

# The readers of outside data: the sources the fuzz targets reach.
set(PDCAL_READER_SOURCES cpp/core/common.cpp cpp/core/json.cpp cpp/model/mechanism.cpp cpp/calib/calibration.cpp
    cpp/calib/second_stage.cpp cpp/calib/described_second_stage.cpp cpp/model/description.cpp
    cpp/model/description_checks.cpp cpp/model/described_errors.cpp cpp/calib/described_calibration.cpp
    cpp/core/table.cpp cpp/calib/csv_fields.cpp cpp/calib/measurement.cpp
    cpp/calib/import_points.cpp cpp/calib/tracker_exports.cpp cpp/calib/tolerances.cpp cpp/calib/noise.cpp
    cpp/sim/nongeometric.cpp cpp/sim/simulation.cpp cpp/app/cli.cpp)
# The fuzz targets' coverage (-fsanitize=fuzzer-no-link: edge counters and comparison tracing,
# a call on every comparison) on the readers only, not on the kinematics and kernels the runtime
# holds besides: there it would only slow the sanitized suite down.
if(PDCAL_FUZZ)
  set_property(SOURCE ${PDCAL_READER_SOURCES} APPEND PROPERTY COMPILE_OPTIONS -fsanitize=fuzzer-no-link)
endif()

# Optimisation in the sanitized build, by what its suites spend their time in (docs/fuzzing.md).
# - Hot (-O2): the numerical sources: the planning searches (millions of small Eigen products), the
#   bundles' cost functions, the exact error model's Jets, the kinematics (built-in and described),
#   the identifiability analyses, the second stage's fits, the design model. clang compiles them
#   at -O2 in the time of -O1 (described_kinematics.cpp 30.8 s against 33.5 s).
# - The rest at the build's -O1, the readers of outside data among them (the fuzz targets run them).
# - Nothing of the engine or the tests at -O0. An object at -O0 carries out-of-line, uninlined
#   copies of every Eigen function it uses (products, evaluators, rows()), and the linker keeps one
#   copy of each for the whole executable, the first it meets: the -O0 test sources, linked first,
#   gave the engine their copies. DescribedIdentification.TheTrackersDriftIsEstimatedFromTheDrift-
#   SetAndRemoved took 39.6 s with the tests' sources at -O0 and 3.5 s at -O1; the sanitized ctest
#   215 s -> 66 s of wall. The orchestration sources compile at -O1 in about the time of -O0
#   (app/commands_identify.cpp 2.8 s against 2.5 s).
if(PDCAL_SANITIZE OR PDCAL_FUZZ)
  set(PDCAL_SANITIZED_HOT_SOURCES cpp/plan/indices.cpp cpp/plan/incremental.cpp cpp/plan/bounds.cpp
    cpp/plan/exact_pass.cpp cpp/plan/lazy_greedy.cpp cpp/plan/search.cpp cpp/plan/planning.cpp cpp/plan/design.cpp
    cpp/plan/gain_state.cpp cpp/plan/relaxation.cpp cpp/plan/space_filling.cpp cpp/calib/bundle.cpp
    cpp/model/errormodel_exact.cpp cpp/model/kinematics.cpp cpp/core/decompositions.cpp cpp/plan/design_model.cpp
    cpp/calib/identifiability.cpp cpp/model/described_kinematics.cpp cpp/model/described_errors.cpp
    cpp/calib/described_bundle.cpp cpp/calib/described_identifiability.cpp cpp/calib/described_second_stage_fit.cpp
    cpp/comp/described_compensation.cpp cpp/plan/described_plan.cpp cpp/calib/second_stage_fit.cpp
    cpp/calib/second_stage_cv.cpp cpp/model/described_workspace.cpp)
  set_property(SOURCE ${PDCAL_SANITIZED_HOT_SOURCES} APPEND PROPERTY COMPILE_OPTIONS -O2)
endif()

# Precompiled headers for the ordinary builds: Eigen, nlohmann's JSON (and pybind11, GoogleTest)
# are parsed once per target instead of once per source, about a fifth of the package build's
# compile time (docs/benchmarks.md); the code generated is the same. Not in the sanitized build,
# whose sources are compiled with different options (-O0 bindings, -O2 planning, fuzzer coverage
# on the readers), which a shared header would have to match.
if(PDCAL_SANITIZE OR PDCAL_FUZZ)
  set(_pdcal_pch_default OFF)
else()
  set(_pdcal_pch_default ON)
endif()
option(PDCAL_PCH "Precompiled headers (Eigen, JSON, pybind11, GoogleTest)" ${_pdcal_pch_default})
set(PDCAL_PCH_HEADERS <algorithm> <cmath> <string> <vector> <sstream> <Eigen/Dense>)
function(pdcal_precompile target)
  if(PDCAL_PCH)
    target_precompile_headers(${target} PRIVATE ${PDCAL_PCH_HEADERS} ${ARGN})
  endif()
endfunction()

function(pdcal_engine_library name)
  add_library(${name} STATIC ${ARGN})
  set_target_properties(${name} PROPERTIES POSITION_INDEPENDENT_CODE ON)
  target_include_directories(${name}
    PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/cpp/include> $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>
    PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/cpp)
  target_compile_options(${name} PRIVATE ${PDCAL_WARNINGS})
  pdcal_precompile(${name} <nlohmann/json.hpp>)
endfunction()

pdcal_engine_library(pdcal_runtime ${PDCAL_RUNTIME_SOURCES})
add_library(pdcal::runtime ALIAS pdcal_runtime)
set_target_properties(pdcal_runtime PROPERTIES EXPORT_NAME runtime)
target_compile_definitions(pdcal_runtime PUBLIC PDCAL_VERSION="${PROJECT_VERSION}")
# AVX2 and FMA where the build machine has them (the planning searches' small dense products over
# 304,920 candidates: about 1.3x, docs/planning.md), public: every object of one link must use the
# same SIMD level, since Eigen's template instantiations of different levels share names but not
# their blocking sizes (a mix corrupts the heap). EIGEN_MAX_ALIGN_BYTES=16 keeps the SSE2 layout of
# every Eigen object, that of Debian's Ceres (Eigen's documented way of linking against a library
# of another SIMD level; Ceres exports no Eigen code). The build then needs a CPU with AVX2 and FMA
# wherever it runs: -DPDCAL_AVX2=OFF (pip: -C cmake.define.PDCAL_AVX2=OFF) for any x86-64.
option(PDCAL_AVX2 "AVX2 and FMA when the build machine has them" ON)
if(PDCAL_AVX2 AND CMAKE_SYSTEM_PROCESSOR MATCHES "x86_64|AMD64|amd64" AND NOT CMAKE_CROSSCOMPILING)
  include(CheckCXXSourceRuns)
  set(CMAKE_REQUIRED_FLAGS "-mavx2 -mfma")
  check_cxx_source_runs("
    #include <immintrin.h>
    int main() {
      if (!__builtin_cpu_supports(\"avx2\") || !__builtin_cpu_supports(\"fma\")) return 1;
      volatile double x = 1.5;
      __m256d a = _mm256_set1_pd(x);
      a = _mm256_fmadd_pd(a, a, a);
      double out[4];
      _mm256_storeu_pd(out, a);
      return out[0] == 3.75 ? 0 : 1;
    }" PDCAL_HOST_HAS_AVX2)
  unset(CMAKE_REQUIRED_FLAGS)
  if(PDCAL_HOST_HAS_AVX2)
    target_compile_options(pdcal_runtime PUBLIC -mavx2 -mfma)
    target_compile_definitions(pdcal_runtime PUBLIC EIGEN_MAX_ALIGN_BYTES=16)
  endif()
endif()
target_link_libraries(pdcal_runtime PUBLIC Eigen3::Eigen Threads::Threads PRIVATE nlohmann_json::nlohmann_json)
# the descriptions' readers: URDF through urdfdom, the closures YAML through yaml-cpp
target_link_libraries(pdcal_runtime PRIVATE urdfdom::urdfdom_model yaml-cpp)

pdcal_engine_library(pdcal ${PDCAL_SOURCES})
add_library(pdcal::pdcal ALIAS pdcal)
target_link_libraries(pdcal PUBLIC pdcal_runtime Ceres::ceres PRIVATE nlohmann_json::nlohmann_json)
# shipped descriptions by short name (pdcal/description.hpp's resolve_mechanism)
set_property(SOURCE cpp/model/description.cpp APPEND PROPERTY COMPILE_DEFINITIONS
  PDCAL_MECHANISMS_DIR="${CMAKE_CURRENT_SOURCE_DIR}/data/mechanisms")

# The engine's internal headers (cpp/core, cpp/app: CSV tables, threads, the file commands)
# for the CLI, the bindings, the tests and the benchmarks; not installed.
add_library(pdcal_internal INTERFACE)
target_include_directories(pdcal_internal INTERFACE ${CMAKE_CURRENT_SOURCE_DIR}/cpp)
target_link_libraries(pdcal_internal INTERFACE pdcal nlohmann_json::nlohmann_json)
target_compile_definitions(pdcal_internal INTERFACE PDCAL_VERSION="${PROJECT_VERSION}")

# ---- the command line: one definition (cpp/app/cli.cpp) for pdcal_cpp and the Python pdcal ----
# --version: the git commit of the source tree, taken at configure time ("unknown" outside a git
# checkout, e.g. an sdist), into one generated source: a new commit recompiles that file only.
set(PDCAL_GIT_COMMIT unknown)
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/.git)
  find_package(Git QUIET)
  if(GIT_FOUND)
    execute_process(COMMAND ${GIT_EXECUTABLE} rev-parse --short=7 HEAD WORKING_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}
                    OUTPUT_VARIABLE _pdcal_commit OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET
                    RESULT_VARIABLE _pdcal_git_rc)
    if(_pdcal_git_rc EQUAL 0 AND _pdcal_commit MATCHES "^[0-9a-f]+$")
      set(PDCAL_GIT_COMMIT ${_pdcal_commit})
    endif()
  endif()
endif()
message(STATUS "pdcal: version ${PROJECT_VERSION}, git ${PDCAL_GIT_COMMIT}")
configure_file(cpp/app/build_info.cpp.in ${CMAKE_CURRENT_BINARY_DIR}/generated/build_info.cpp @ONLY)
add_library(pdcal_cli STATIC cpp/app/cli.cpp ${CMAKE_CURRENT_BINARY_DIR}/generated/build_info.cpp)
set_target_properties(pdcal_cli PROPERTIES POSITION_INDEPENDENT_CODE ON)
target_compile_options(pdcal_cli PRIVATE ${PDCAL_WARNINGS})
target_link_libraries(pdcal_cli PUBLIC pdcal_internal PRIVATE CLI11::CLI11)
add_executable(pdcal_cpp cpp/app/main.cpp)
target_compile_options(pdcal_cpp PRIVATE ${PDCAL_WARNINGS})
target_link_libraries(pdcal_cpp PRIVATE pdcal_cli)

# ---- the Python module -------------------------------------------------------
if(PDCAL_BUILD_PYTHON)
  find_package(Python 3.9 REQUIRED COMPONENTS Interpreter Development.Module)
  find_package(pybind11 3 CONFIG REQUIRED)
  set(PDCAL_BINDING_SOURCES
    bindings/module.cpp bindings/bind_kinematics.cpp bindings/bind_errormodel.cpp bindings/bind_model.cpp
    bindings/bind_measurement.cpp bindings/bind_identification.cpp bindings/bind_campaign.cpp
    bindings/bind_planning.cpp bindings/bind_cli.cpp bindings/bind_second_stage.cpp bindings/bind_described.cpp
    bindings/bind_described_errors.cpp bindings/bind_described_campaign.cpp bindings/bind_described_plan.cpp
    bindings/bind_described_compensation.cpp bindings/bind_described_second_stage.cpp)
  pybind11_add_module(_core MODULE ${PDCAL_BINDING_SOURCES})
  if(PDCAL_SANITIZE OR PDCAL_FUZZ)
    # The bindings (pybind11 templates, a third of the sanitized build's compile time) at -O0
    # there, with ASan but not UBSan, and no line tables: the sanitized Python tests spend their
    # time in the engine, whose objects carry both sanitizers. bind_identification.cpp compiles in
    # 15.5 s against 24.6 s with UBSan and -g1 (29.9 s at -O1). Linked first, they give the module
    # their -O0 copies of the Eigen functions they use; the sanitized Python tests take 51 s.
    set_source_files_properties(${PDCAL_BINDING_SOURCES} PROPERTIES COMPILE_OPTIONS "-O0;-fno-sanitize=undefined;-g0")
  endif()
  target_compile_options(_core PRIVATE ${PDCAL_WARNINGS})
  pdcal_precompile(_core <pybind11/pybind11.h> <pybind11/eigen.h> <pybind11/stl.h>)
  target_link_libraries(_core PRIVATE pdcal_internal pdcal_cli)
  install(TARGETS _core DESTINATION pdcal)
  install(TARGETS pdcal_cpp DESTINATION ${SKBUILD_SCRIPTS_DIR})
endif()

# ---- install and export for find_package(pdcal) ------------------------------
install(TARGETS pdcal_runtime EXPORT pdcalRuntimeTargets
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR} ${PDCAL_DEV_INSTALL}
  INCLUDES DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(EXPORT pdcalRuntimeTargets NAMESPACE pdcal:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/pdcal ${PDCAL_DEV_INSTALL})
install(TARGETS pdcal EXPORT pdcalTargets
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR} ${PDCAL_DEV_INSTALL}
  INCLUDES DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(TARGETS pdcal_cpp RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR} ${PDCAL_DEV_INSTALL})
install(DIRECTORY cpp/include/pdcal DESTINATION ${CMAKE_INSTALL_INCLUDEDIR} ${PDCAL_DEV_INSTALL})
install(EXPORT pdcalTargets NAMESPACE pdcal:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/pdcal ${PDCAL_DEV_INSTALL})
configure_package_config_file(cmake/pdcalConfig.cmake.in
  ${CMAKE_CURRENT_BINARY_DIR}/pdcalConfig.cmake
  INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/pdcal)
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/pdcalConfigVersion.cmake
  COMPATIBILITY SameMajorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/pdcalConfig.cmake
  ${CMAKE_CURRENT_BINARY_DIR}/pdcalConfigVersion.cmake
  DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/pdcal ${PDCAL_DEV_INSTALL})

# ---- tests and benchmarks ----------------------------------------------------
if(PDCAL_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  include(GoogleTest)
  add_executable(pdcal_tests
    tests/cpp/test_kinematics.cpp tests/cpp/test_errormodel.cpp tests/cpp/test_identifiability.cpp
    tests/cpp/test_validation.cpp tests/cpp/test_measurement.cpp tests/cpp/test_identification.cpp
    tests/cpp/test_compensation.cpp tests/cpp/test_simulation.cpp tests/cpp/test_planning.cpp tests/cpp/test_design.cpp
    tests/cpp/test_plan_command.cpp tests/cpp/test_runtime.cpp tests/cpp/test_rotation.cpp
    tests/cpp/test_readers.cpp tests/cpp/test_observations.cpp tests/cpp/test_tracker_import.cpp
    tests/cpp/test_nongeometric.cpp tests/cpp/test_second_stage.cpp tests/cpp/test_noise_estimation.cpp
    tests/cpp/test_tracker_exports.cpp tests/cpp/test_description.cpp
    tests/cpp/test_described_errors.cpp tests/cpp/test_reference_description.cpp
    tests/cpp/test_described_campaign.cpp tests/cpp/test_described_plan.cpp tests/cpp/test_described_compensation.cpp
    tests/cpp/test_described_second_stage.cpp)
  target_compile_options(pdcal_tests PRIVATE ${PDCAL_WARNINGS})
  pdcal_precompile(pdcal_tests <gtest/gtest.h> <nlohmann/json.hpp>)
  # test_runtime.cpp counts the mallocs of the engine (Eigen's dynamic matrices) through the linker.
  if(CMAKE_SYSTEM_NAME STREQUAL "Linux")
    target_link_options(pdcal_tests PRIVATE -Wl,--wrap=malloc,--wrap=calloc,--wrap=realloc)
    target_compile_definitions(pdcal_tests PRIVATE PDCAL_TEST_WRAP_MALLOC)
  endif()
  target_link_libraries(pdcal_tests PRIVATE pdcal_internal GTest::gtest GTest::gtest_main)
  target_compile_definitions(pdcal_tests PRIVATE
    PDCAL_SOURCE_DIR="${CMAKE_CURRENT_SOURCE_DIR}"
    PDCAL_BINARY_DIR="${CMAKE_CURRENT_BINARY_DIR}"
    PDCAL_CLI="$<TARGET_FILE:pdcal_cpp>")
  gtest_discover_tests(pdcal_tests DISCOVERY_TIMEOUT 60 PROPERTIES ENVIRONMENT "OMP_NUM_THREADS=1")
  add_dependencies(pdcal_tests pdcal_cpp)
  list(JOIN PDCAL_RUNTIME_SOURCES "," _pdcal_runtime_sources)
  add_test(NAME consumer_find_package COMMAND ${CMAKE_COMMAND} -DPDCAL_BUILD=${CMAKE_CURRENT_BINARY_DIR}
           -DPDCAL_SOURCE=${CMAKE_CURRENT_SOURCE_DIR} -DGENERATOR=${CMAKE_GENERATOR}
           -DRUNTIME_SOURCES=${_pdcal_runtime_sources}
           -P ${CMAKE_CURRENT_SOURCE_DIR}/tests/consumer/run.cmake)
endif()
if(PDCAL_FUZZ)
  add_subdirectory(tests/fuzz)
endif()
if(PDCAL_BUILD_BENCH)
  foreach(name bench_kinematics bench_jacobian bench_identification bench_compensation bench_planning bench_plan_grid
               bench_described bench_described_campaign bench_described_plan)
    add_executable(${name} bench/${name}.cpp)
    target_compile_options(${name} PRIVATE ${PDCAL_WARNINGS})
    target_link_libraries(${name} PRIVATE pdcal_internal)
  endforeach()
  # bench_compensation counts Eigen's mallocs too (the controller calls allocate nothing)
  if(CMAKE_SYSTEM_NAME STREQUAL "Linux")
    target_link_options(bench_compensation PRIVATE -Wl,--wrap=malloc)
    target_compile_definitions(bench_compensation PRIVATE PDCAL_BENCH_WRAP_MALLOC)
  endif()
endif()

# ---- the C API and the LinuxCNC kinematics module ------------------------------
add_subdirectory(cpp/c)
