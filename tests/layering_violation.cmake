# Builds a throwaway tree whose libruntime includes Embree and expects check_layering to fail.
file(REMOVE_RECURSE ${WORK})
file(MAKE_DIRECTORY ${WORK}/libruntime/src ${WORK}/formats/src)
file(WRITE ${WORK}/libruntime/src/bad.cpp "#include <embree3/rtcore.h>\n")
execute_process(COMMAND ${CMAKE_COMMAND} -DPROBEFORGE_ROOT=${WORK} -P ${SCRIPT} RESULT_VARIABLE result
                OUTPUT_QUIET ERROR_VARIABLE err)
if(result EQUAL 0)
  message(FATAL_ERROR "check_layering accepted libruntime including embree3")
endif()
if(NOT err MATCHES "libruntime/src/bad.cpp")
  message(FATAL_ERROR "check_layering failed without naming the file: ${err}")
endif()
file(WRITE ${WORK}/libruntime/src/bad.cpp "#include <vector>\n")
file(WRITE ${WORK}/formats/src/up.cpp "#include \"probeforge/runtime/baked_folder.h\"\n")
execute_process(COMMAND ${CMAKE_COMMAND} -DPROBEFORGE_ROOT=${WORK} -P ${SCRIPT} RESULT_VARIABLE result
                OUTPUT_QUIET ERROR_QUIET)
if(result EQUAL 0)
  message(FATAL_ERROR "check_layering accepted formats including libruntime")
endif()
