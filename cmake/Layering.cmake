# The layer rule, checked at configure time so a violation fails the build:
# nothing under formats/ or libruntime/ may include a third-party header or a libbake
# header. tests/layering runs the same script, so the failure also shows in ctest.
function(probeforge_check_layering)
  execute_process(
    COMMAND ${CMAKE_COMMAND} -DPROBEFORGE_ROOT=${PROJECT_SOURCE_DIR} -P ${PROJECT_SOURCE_DIR}/cmake/check_layering.cmake
    RESULT_VARIABLE result OUTPUT_VARIABLE out ERROR_VARIABLE err)
  if(NOT result EQUAL 0)
    message(FATAL_ERROR "layering check failed:\n${out}${err}")
  endif()
endfunction()
