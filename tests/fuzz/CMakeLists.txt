# libFuzzer targets, one per reader of outside data (docs/fuzzing.md). Built only with
# PDCAL_FUZZ=ON and clang; the engine is then compiled with ASan, UBSan and fuzzer coverage
# (top CMakeLists.txt), and each target links it with -fsanitize=fuzzer.
set(PDCAL_FUZZ_TARGETS measurements poses actuators targets plan mechanism errors calibration cli points tolerances
    nongeometric)
# The one command-line definition (run_cli), compiled into the cli target with stub commands.
set(PDCAL_FUZZ_CLI_SOURCE ${PROJECT_SOURCE_DIR}/cpp/app/cli.cpp)

# The readers: the runtime engine (mechanism, errors and calibration files) and the CSV
# tables and measurements, compiled here with the instrumentation; the rest of the engine (the
# Ceres solvers, planning, the commands) is left out, the sanitized build covers it.
set(PDCAL_FUZZ_READER_SOURCES ${PDCAL_RUNTIME_SOURCES} cpp/core/table.cpp cpp/calib/measurement.cpp
    cpp/calib/import_points.cpp cpp/calib/tolerances.cpp cpp/calib/noise.cpp cpp/sim/nongeometric.cpp)
list(TRANSFORM PDCAL_FUZZ_READER_SOURCES PREPEND ${PROJECT_SOURCE_DIR}/)
add_library(pdcal_fuzz_readers STATIC ${PDCAL_FUZZ_READER_SOURCES})
target_include_directories(pdcal_fuzz_readers PUBLIC ${PROJECT_SOURCE_DIR}/cpp/include ${PROJECT_SOURCE_DIR}/cpp)
target_compile_definitions(pdcal_fuzz_readers PUBLIC PDCAL_VERSION="${PROJECT_VERSION}")
target_link_libraries(pdcal_fuzz_readers PUBLIC Eigen3::Eigen Threads::Threads nlohmann_json::nlohmann_json)

add_custom_target(pdcal_fuzz)
foreach(t ${PDCAL_FUZZ_TARGETS})
  add_executable(fuzz_${t} fuzz_${t}.cpp)
  target_compile_options(fuzz_${t} PRIVATE ${PDCAL_WARNINGS})
  target_link_libraries(fuzz_${t} PRIVATE pdcal_fuzz_readers)
  target_link_options(fuzz_${t} PRIVATE -fsanitize=fuzzer)
  add_dependencies(pdcal_fuzz fuzz_${t})
endforeach()
# The CLI target also checks --tracker-pose and --noise with the parsers of the simulation.
target_sources(fuzz_cli PRIVATE ${PDCAL_FUZZ_CLI_SOURCE} ${PROJECT_SOURCE_DIR}/cpp/sim/simulation.cpp)
target_link_libraries(fuzz_cli PRIVATE CLI11::CLI11)
