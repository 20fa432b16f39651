# Fails when the include closure of HEADER (the project's own headers it pulls in, directly or
# through other headers) contains a path matching one of the FORBIDDEN substrings.
#   cmake -DCXX=<compiler> -DINCLUDE_DIR=<include/> -DHEADER=<dcmpc/...hpp> "-DFORBIDDEN=a;b" -P header_closure.cmake
# -MM -MG lists the dependencies without needing the third-party headers (Eigen) to exist.
file(WRITE "${CMAKE_CURRENT_BINARY_DIR}/header_closure_tu.cpp" "#include \"${HEADER}\"\n")
execute_process(COMMAND "${CXX}" -std=c++17 -MM -MG -I "${INCLUDE_DIR}" "${CMAKE_CURRENT_BINARY_DIR}/header_closure_tu.cpp"
  OUTPUT_VARIABLE deps RESULT_VARIABLE rc ERROR_VARIABLE err)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "the compiler could not list the includes of ${HEADER}: ${err}")
endif()
string(REPLACE "\\\n" " " deps "${deps}")
string(FIND "${deps}" "${HEADER}" found_self)
if(found_self EQUAL -1)
  message(FATAL_ERROR "the dependency list does not contain ${HEADER} itself (the check would be vacuous): ${deps}")
endif()
foreach(bad ${FORBIDDEN})
  string(FIND "${deps}" "${bad}" pos)
  if(NOT pos EQUAL -1)
    message(FATAL_ERROR "${HEADER} pulls in a header matching '${bad}':\n${deps}")
  endif()
endforeach()
message(STATUS "${HEADER} includes: ${deps}")
