# The C API (pdcal_c), its C test, and the LinuxCNC kinematics module pdcalkins (built when
# LinuxCNC's headers, linuxcnc-uspace-dev, are found). Included from the top CMakeLists.txt.
if(DEFINED SKBUILD AND NOT PDCAL_BUILD_TESTS)
  return()  # the Python package does not use them (its tree shared with ctest does)
endif()
enable_language(C)

# The runtime library: pdcal::runtime once the engine provides it, the whole engine until then.
if(TARGET pdcal_runtime)
  set(PDCAL_C_ENGINE pdcal_runtime)
else()
  set(PDCAL_C_ENGINE pdcal)
endif()

add_library(pdcal_c STATIC pdcal_c.cpp pdcal_c_described.cpp)
add_library(pdcal::c ALIAS pdcal_c)
set_target_properties(pdcal_c PROPERTIES POSITION_INDEPENDENT_CODE ON EXPORT_NAME c)
target_include_directories(pdcal_c PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_compile_options(pdcal_c PRIVATE ${PDCAL_WARNINGS})
target_link_libraries(pdcal_c PUBLIC ${PDCAL_C_ENGINE})

install(TARGETS pdcal_c EXPORT pdcalRuntimeTargets ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR} ${PDCAL_DEV_INSTALL})
install(FILES include/pdcal_c.h DESTINATION ${CMAKE_INSTALL_INCLUDEDIR} ${PDCAL_DEV_INSTALL})

if(PDCAL_BUILD_TESTS)
  # A C program on the C API; it also counts allocations in the per-call functions.
  add_executable(pdcal_c_test test_pdcal_c.c)
  set_target_properties(pdcal_c_test PROPERTIES LINKER_LANGUAGE CXX)
  target_link_libraries(pdcal_c_test PRIVATE pdcal_c m)
  target_compile_definitions(pdcal_c_test PRIVATE PDCAL_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  # the calibration it uses: the bundle identification of data/tracker-sim-A
  add_test(NAME c_api_calibration COMMAND pdcal_cpp identify ${PROJECT_SOURCE_DIR}/data/tracker-sim-A/measurements.csv
           -o ${CMAKE_BINARY_DIR}/c_api_cal.json)
  set_tests_properties(c_api_calibration PROPERTIES FIXTURES_SETUP c_api_cal)
  # and one with a second stage (calibration version 2): the preset machine on a maximin plan
  set(_c2 ${CMAKE_BINARY_DIR}/c_api_ng)
  add_test(NAME c_api_calibration_second_stage COMMAND sh -c
           "mkdir -p '${_c2}' && '$<TARGET_FILE:pdcal_cpp>' plan --method maximin -n 60 --both-directions -o '${_c2}/plan.csv' >/dev/null && '$<TARGET_FILE:pdcal_cpp>' simulate --identify '${_c2}/plan.csv' --n-verify 5 --seed 3 --nongeometric paper-experiment -o '${_c2}/m.csv' >/dev/null && '$<TARGET_FILE:pdcal_cpp>' identify '${_c2}/m.csv' -o '${_c2}/cal1.json' >/dev/null && '$<TARGET_FILE:pdcal_cpp>' second-stage '${_c2}/m.csv' --calibration '${_c2}/cal1.json' -o '${_c2}/cal2.json'")
  set_tests_properties(c_api_calibration_second_stage PROPERTIES FIXTURES_SETUP c_api_cal2)
  add_test(NAME c_api COMMAND pdcal_c_test ${CMAKE_BINARY_DIR}/c_api_cal.json ${_c2}/cal1.json ${_c2}/cal2.json)
  set_tests_properties(c_api PROPERTIES FIXTURES_REQUIRED "c_api_cal;c_api_cal2")
  # the described handle (pdcal_described_*): the hexapod and the UR5, a calibration of seeded
  # random classic errors of the hexapod written by a helper
  add_executable(pdcal_c_described_cal pdcal_c_described_cal.cpp)
  target_link_libraries(pdcal_c_described_cal PRIVATE ${PDCAL_C_ENGINE})
  add_executable(pdcal_c_described_test test_pdcal_c_described.c)
  set_target_properties(pdcal_c_described_test PROPERTIES LINKER_LANGUAGE CXX)
  target_link_libraries(pdcal_c_described_test PRIVATE pdcal_c m)
  set(_m ${PROJECT_SOURCE_DIR}/data/mechanisms)
  add_test(NAME c_api_described_calibration COMMAND pdcal_c_described_cal ${_m}/hexapod/hexapod.urdf classic 11
           ${CMAKE_BINARY_DIR}/c_api_described_cal.json)
  set_tests_properties(c_api_described_calibration PROPERTIES FIXTURES_SETUP c_api_described_cal)
  add_test(NAME c_api_described COMMAND pdcal_c_described_test ${_m}/hexapod/hexapod.urdf ${_m}/ur5/ur5_robot.urdf
           ${CMAKE_BINARY_DIR}/c_api_described_cal.json)
  set_tests_properties(c_api_described PROPERTIES FIXTURES_REQUIRED c_api_described_cal)
  # pdcal_create on one mechanism and calibration file (the errors catalog's C API entries)
  add_executable(pdcal_c_create pdcal_c_create.c)
  set_target_properties(pdcal_c_create PROPERTIES LINKER_LANGUAGE CXX)
  target_link_libraries(pdcal_c_create PRIVATE pdcal_c)
endif()

# ---- LinuxCNC: the kinematics module pdcalkins.so -------------------------------------
find_path(LINUXCNC_INCLUDE_DIR NAMES kinematics.h rtapi.h hal.h PATH_SUFFIXES linuxcnc
          DOC "LinuxCNC's headers (Debian: linuxcnc-uspace-dev)")
if(NOT LINUXCNC_INCLUDE_DIR)
  message(STATUS "pdcal: LinuxCNC headers not found (linuxcnc-uspace-dev): the pdcalkins module is not built")
  return()
endif()
# Where rtapi_app loads modules from (it takes module names only, no paths): the RTLIBDIR of
# LinuxCNC's Makefile.modinc, else Debian's default.
set(_rtlib /usr/lib/linuxcnc/modules)
find_file(LINUXCNC_MODINC Makefile.modinc PATHS /usr/share/linuxcnc /usr/local/share/linuxcnc NO_DEFAULT_PATH)
if(LINUXCNC_MODINC)
  file(STRINGS ${LINUXCNC_MODINC} _lines REGEX "^RTLIBDIR :?= ")
  foreach(l ${_lines})
    string(REGEX REPLACE "^RTLIBDIR :?= *" "" _dir "${l}")
    if(NOT _dir MATCHES "\\$" AND EXISTS "${_dir}")
      set(_rtlib ${_dir})
      break()
    endif()
  endforeach()
endif()
set(PDCAL_LINUXCNC_MODULE_DIR ${_rtlib} CACHE PATH "Directory rtapi_app loads LinuxCNC modules from")
message(STATUS "pdcal: LinuxCNC headers ${LINUXCNC_INCLUDE_DIR}; pdcalkins installs to ${PDCAL_LINUXCNC_MODULE_DIR}")

# The realtime flags of Makefile.modinc for uspace.
set(PDCAL_RTAPI_DEFS RTAPI _GNU_SOURCE realtime USPACE __MODULE__ SIM)
set(PDCAL_RTAPI_FLAGS -fno-fast-math -fno-unsafe-math-optimizations -fno-builtin-sin -fno-builtin-cos
    -fno-builtin-sincos)

add_library(pdcalkins MODULE pdcalkins.c)
set_target_properties(pdcalkins PROPERTIES PREFIX "" OUTPUT_NAME pdcalkins SUFFIX ".so"
  LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/linuxcnc LINKER_LANGUAGE CXX)
target_include_directories(pdcalkins PRIVATE ${LINUXCNC_INCLUDE_DIR})
target_compile_definitions(pdcalkins PRIVATE ${PDCAL_RTAPI_DEFS})
target_compile_options(pdcalkins PRIVATE ${PDCAL_RTAPI_FLAGS} -Wall)
# Export only what rtapi_app and motmod look up (as Makefile.modinc's version script does):
# the engine's C++ symbols stay local, so they cannot clash with other modules in rtapi_app.
target_link_options(pdcalkins PRIVATE -Wl,--version-script=${CMAKE_CURRENT_SOURCE_DIR}/pdcalkins.ver
                    -Wl,--as-needed -Wl,-Bsymbolic)
set_property(TARGET pdcalkins APPEND PROPERTY LINK_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/pdcalkins.ver)
target_link_libraries(pdcalkins PRIVATE pdcal_c m)
install(FILES $<TARGET_FILE:pdcalkins> DESTINATION ${PDCAL_LINUXCNC_MODULE_DIR}
        PERMISSIONS OWNER_READ OWNER_WRITE GROUP_READ WORLD_READ COMPONENT linuxcnc EXCLUDE_FROM_ALL)

# A kinematics module's own kinematicsInverse / kinematicsForward run outside rtapi_app (dlopen,
# a few HAL functions of its own): LinuxCNC's genhexkins against pdcalkins on the hexapod
# (tests/python/test_linuxcnc_described.py).
if(PDCAL_BUILD_TESTS)
  add_executable(kins_harness ${PROJECT_SOURCE_DIR}/tests/linuxcnc/kins_harness.c ${PROJECT_SOURCE_DIR}/bench/linuxcnc/hal_stub.c)
  set_target_properties(kins_harness PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/linuxcnc
                        ENABLE_EXPORTS ON)
  target_include_directories(kins_harness PRIVATE ${LINUXCNC_INCLUDE_DIR})
  target_compile_definitions(kins_harness PRIVATE ${PDCAL_RTAPI_DEFS})
  target_link_libraries(kins_harness PRIVATE ${CMAKE_DL_LIBS})
  add_dependencies(kins_harness pdcalkins)
endif()

# The per-call benchmark of the module's own kinematicsInverse / kinematicsForward, with the
# few HAL/RTAPI functions the module calls provided by a stub.
if(PDCAL_BUILD_BENCH)
  add_executable(bench_pdcalkins ${PROJECT_SOURCE_DIR}/bench/linuxcnc/bench_pdcalkins.cpp pdcalkins.c
                 ${PROJECT_SOURCE_DIR}/bench/linuxcnc/hal_stub.c)
  set_target_properties(bench_pdcalkins PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR})
  target_include_directories(bench_pdcalkins PRIVATE ${LINUXCNC_INCLUDE_DIR})
  set_source_files_properties(pdcalkins.c ${PROJECT_SOURCE_DIR}/bench/linuxcnc/hal_stub.c PROPERTIES
    COMPILE_DEFINITIONS "RTAPI;_GNU_SOURCE;realtime;USPACE;__MODULE__;SIM")
  target_compile_definitions(bench_pdcalkins PRIVATE PDCAL_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                             PDCAL_BINARY_DIR="${CMAKE_BINARY_DIR}")
  target_link_libraries(bench_pdcalkins PRIVATE pdcal_c pdcal m)  # the bench identifies its calibration first
endif()
