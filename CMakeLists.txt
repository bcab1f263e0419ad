cmake_minimum_required(VERSION 3.18)
if(DEFINED SKBUILD_PROJECT_VERSION)
  project(pdcal VERSION ${SKBUILD_PROJECT_VERSION} LANGUAGES CXX)
else()
  project(pdcal VERSION 0.1.0 LANGUAGES CXX)
endif()

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "" FORCE)
endif()

option(PDCAL_BUILD_TESTS "Build the GoogleTest suite" ON)
option(PDCAL_BUILD_PYTHON "Build the pybind11 module" OFF)
option(PDCAL_BUILD_BENCH "Build the benchmarks" ON)
if(DEFINED SKBUILD)
  set(PDCAL_BUILD_PYTHON ON)
  set(PDCAL_BUILD_TESTS OFF)
  set(PDCAL_BUILD_BENCH OFF)
endif()

include(GNUInstallDirs)
include(CMakePackageConfigHelpers)

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(Ceres REQUIRED)
find_package(Threads REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(CLI11 REQUIRED)

set(PDCAL_WARNINGS -Wall -Wextra -Wpedantic -Wshadow -Wno-unused-parameter)

# ---- the engine: one static, position-independent library -------------------
file(GLOB PDCAL_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/cpp/src/*.cpp)
add_library(pdcal STATIC ${PDCAL_SOURCES})
add_library(pdcal::pdcal ALIAS pdcal)
set_target_properties(pdcal PROPERTIES POSITION_INDEPENDENT_CODE ON)
target_include_directories(pdcal PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/cpp/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_compile_definitions(pdcal PUBLIC PDCAL_VERSION="${PROJECT_VERSION}")
target_compile_options(pdcal PRIVATE ${PDCAL_WARNINGS})
target_link_libraries(pdcal PUBLIC Eigen3::Eigen Ceres::ceres Threads::Threads nlohmann_json::nlohmann_json)

# ---- the compiled CLI --------------------------------------------------------
file(GLOB PDCAL_CLI_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/cpp/cli/*.cpp)
add_executable(pdcal_cpp ${PDCAL_CLI_SOURCES})
target_compile_options(pdcal_cpp PRIVATE ${PDCAL_WARNINGS})
target_link_libraries(pdcal_cpp PRIVATE pdcal CLI11::CLI11)

# ---- the Python module -------------------------------------------------------
if(PDCAL_BUILD_PYTHON)
  find_package(Python 3.9 REQUIRED COMPONENTS Interpreter Development.Module)
  find_package(pybind11 3 CONFIG REQUIRED)
  file(GLOB PDCAL_BINDING_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/bindings/*.cpp)
  pybind11_add_module(_core MODULE ${PDCAL_BINDING_SOURCES})
  target_compile_options(_core PRIVATE ${PDCAL_WARNINGS})
  target_link_libraries(_core PRIVATE pdcal)
  install(TARGETS _core DESTINATION pdcal)
  install(TARGETS pdcal_cpp DESTINATION ${SKBUILD_SCRIPTS_DIR})
endif()

# ---- install and export for find_package(pdcal) ------------------------------
if(NOT DEFINED SKBUILD)
  install(TARGETS pdcal EXPORT pdcalTargets
    ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
    INCLUDES DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
  install(TARGETS pdcal_cpp RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
  install(DIRECTORY cpp/include/pdcal DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
  install(EXPORT pdcalTargets NAMESPACE pdcal:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/pdcal)
  configure_package_config_file(cmake/pdcalConfig.cmake.in
    ${CMAKE_CURRENT_BINARY_DIR}/pdcalConfig.cmake
    INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/pdcal)
  write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/pdcalConfigVersion.cmake
    COMPATIBILITY SameMajorVersion)
  install(FILES ${CMAKE_CURRENT_BINARY_DIR}/pdcalConfig.cmake
    ${CMAKE_CURRENT_BINARY_DIR}/pdcalConfigVersion.cmake
    DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/pdcal)
endif()

# ---- tests and benchmarks ----------------------------------------------------
if(PDCAL_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  include(GoogleTest)
  file(GLOB PDCAL_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/tests/cpp/*.cpp)
  add_executable(pdcal_tests ${PDCAL_TEST_SOURCES})
  target_compile_options(pdcal_tests PRIVATE ${PDCAL_WARNINGS})
  target_link_libraries(pdcal_tests PRIVATE pdcal GTest::gtest GTest::gtest_main)
  target_compile_definitions(pdcal_tests PRIVATE
    PDCAL_SOURCE_DIR="${CMAKE_CURRENT_SOURCE_DIR}"
    PDCAL_BINARY_DIR="${CMAKE_CURRENT_BINARY_DIR}"
    PDCAL_CLI="$<TARGET_FILE:pdcal_cpp>")
  gtest_discover_tests(pdcal_tests DISCOVERY_TIMEOUT 60 PROPERTIES ENVIRONMENT "OMP_NUM_THREADS=1")
  add_dependencies(pdcal_tests pdcal_cpp)
  add_test(NAME consumer_find_package COMMAND ${CMAKE_COMMAND} -DPDCAL_BUILD=${CMAKE_CURRENT_BINARY_DIR}
           -DPDCAL_SOURCE=${CMAKE_CURRENT_SOURCE_DIR} -DGENERATOR=${CMAKE_GENERATOR}
           -P ${CMAKE_CURRENT_SOURCE_DIR}/tests/consumer/run.cmake)
endif()
if(PDCAL_BUILD_BENCH)
  file(GLOB PDCAL_BENCH_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/bench/*.cpp)
  foreach(src ${PDCAL_BENCH_SOURCES})
    get_filename_component(name ${src} NAME_WE)
    add_executable(${name} ${src})
    target_compile_options(${name} PRIVATE ${PDCAL_WARNINGS})
    target_link_libraries(${name} PRIVATE pdcal)
  endforeach()
endif()

# ---- the C API and the LinuxCNC kinematics module ------------------------------
add_subdirectory(cpp/c)
