# libFuzzer targets, one per reader of outside data (docs/fuzzing.md). Built only with
# PDCAL_FUZZ=ON and clang; the engine is then compiled with ASan, UBSan and fuzzer coverage
# (top CMakeLists.txt), and each target links it with -fsanitize=fuzzer.
set(PDCAL_FUZZ_TARGETS measurements poses actuators targets plan mechanism errors calibration cli points exports tolerances
    nongeometric description)

# The targets link the engine of this build (top CMakeLists.txt), which PDCAL_FUZZ compiles with
# ASan + UBSan, and the readers among its sources with the fuzzer's coverage: the same objects
# serve the sanitized C++ suite, pdcal_cpp and the module.
add_custom_target(pdcal_fuzz)
foreach(t ${PDCAL_FUZZ_TARGETS})
  add_executable(fuzz_${t} fuzz_${t}.cpp)
  target_compile_options(fuzz_${t} PRIVATE ${PDCAL_WARNINGS})
  target_link_libraries(fuzz_${t} PRIVATE pdcal_internal)
  target_compile_options(fuzz_${t} PRIVATE -fsanitize=fuzzer-no-link)
  target_link_options(fuzz_${t} PRIVATE -fsanitize=fuzzer)
  add_dependencies(pdcal_fuzz fuzz_${t})
endforeach()
# The CLI target: run_cli of the cli library on the target's stub commands (they define the
# command functions, so no command object of the engine library is linked); it also checks
# --tracker-pose and --noise with the parsers of the simulation.
target_link_libraries(fuzz_cli PRIVATE pdcal_cli)
