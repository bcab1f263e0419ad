# ctest driver: install the built engine to a prefix, check that the runtime library stays free
# of Ceres, build the consumer against pdcal::runtime alone, and run it on a calibration file
# made by the installed pdcal_cpp.
# -D: PDCAL_BUILD, PDCAL_SOURCE, GENERATOR, RUNTIME_SOURCES (PDCAL_RUNTIME_SOURCES joined by ",").
set(prefix ${PDCAL_BUILD}/consumer/prefix)
file(REMOVE_RECURSE ${PDCAL_BUILD}/consumer)
# The component `dev` (the C++ package): the build tree may be the Python package's too.
execute_process(COMMAND ${CMAKE_COMMAND} --install ${PDCAL_BUILD} --prefix ${prefix} --component dev
                RESULT_VARIABLE rc OUTPUT_QUIET)
if(rc)
  message(FATAL_ERROR "cmake --install failed: ${rc}")
endif()

# 1. The installed runtime target's link interface must not mention Ceres.
file(GLOB runtime_exports ${prefix}/lib*/cmake/pdcal/pdcalRuntimeTargets*.cmake)
if(NOT runtime_exports)
  message(FATAL_ERROR "no pdcalRuntimeTargets*.cmake under ${prefix}")
endif()
foreach(f ${runtime_exports})
  file(READ ${f} text)
  string(TOLOWER "${text}" text)
  string(FIND "${text}" "ceres" at)
  if(NOT at EQUAL -1)
    message(FATAL_ERROR "${f} mentions ceres: pdcal::runtime must not depend on Ceres")
  endif()
endforeach()

# 2. No source of the runtime library includes a Ceres header, directly or through the
#    engine's own headers (cpp/include, cpp/).
if(NOT RUNTIME_SOURCES)
  message(FATAL_ERROR "RUNTIME_SOURCES is empty (pass PDCAL_RUNTIME_SOURCES from CMakeLists.txt)")
endif()
string(REPLACE "," ";" queue "${RUNTIME_SOURCES}")
set(seen "")
while(queue)
  list(POP_FRONT queue file)
  if(file IN_LIST seen)
    continue()
  endif()
  list(APPEND seen ${file})
  file(STRINGS ${PDCAL_SOURCE}/${file} includes REGEX "^[ \t]*#[ \t]*include[ \t]*[<\"]")
  foreach(line ${includes})
    string(REGEX REPLACE "^[ \t]*#[ \t]*include[ \t]*[<\"]([^>\"]+)[>\"].*" "\\1" inc "${line}")
    string(TOLOWER "${inc}" inc_lower)
    if(inc_lower MATCHES "^ceres/")
      message(FATAL_ERROR "${file} includes <${inc}>: the runtime library must not include Ceres")
    endif()
    foreach(dir cpp/include cpp)
      if(EXISTS ${PDCAL_SOURCE}/${dir}/${inc})
        list(APPEND queue ${dir}/${inc})
        break()
      endif()
    endforeach()
  endforeach()
endwhile()
list(LENGTH seen n_seen)
message(STATUS "runtime: ${n_seen} sources and engine headers, no Ceres include")

# 3. A calibration file, made by the installed CLI (the paper's 35 identifiable errors).
set(cal ${PDCAL_BUILD}/consumer/calibration.json)
execute_process(COMMAND ${prefix}/bin/pdcal_cpp identify ${PDCAL_SOURCE}/data/tracker-sim-A/measurements.csv
                --method linear --fit paper -o ${cal} RESULT_VARIABLE rc OUTPUT_QUIET ERROR_VARIABLE err)
if(rc)
  message(FATAL_ERROR "pdcal_cpp identify failed: ${rc} ${err}")
endif()

# 4. The consumer, against pdcal::runtime.
execute_process(COMMAND ${CMAKE_COMMAND} -S ${PDCAL_SOURCE}/tests/consumer -B ${PDCAL_BUILD}/consumer/build
                -G ${GENERATOR} -DCMAKE_PREFIX_PATH=${prefix} -DCMAKE_BUILD_TYPE=Release RESULT_VARIABLE rc)
if(rc)
  message(FATAL_ERROR "configuring the consumer failed: ${rc}")
endif()
execute_process(COMMAND ${CMAKE_COMMAND} --build ${PDCAL_BUILD}/consumer/build RESULT_VARIABLE rc)
if(rc)
  message(FATAL_ERROR "building the consumer failed: ${rc}")
endif()
execute_process(COMMAND ${PDCAL_BUILD}/consumer/build/consumer ${cal} ${PDCAL_SOURCE}/data/mechanisms/hexapod/hexapod.urdf
                RESULT_VARIABLE rc OUTPUT_VARIABLE out)
message(STATUS "${out}")
if(rc OR NOT out MATCHES "q = 202.786405 459.619408 459.619408 237.286971 237.286971"
   OR NOT out MATCHES "calibration: linear, 35 identified errors" OR NOT out MATCHES "described hexapod: 6 actuators")
  message(FATAL_ERROR "the consumer gave a wrong answer (exit ${rc}): ${out}")
endif()
