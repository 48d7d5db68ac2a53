# SPDX-License-Identifier: MIT
find_library(CMOCKA_LIB cmocka REQUIRED)
find_path(CMOCKA_INCLUDE cmocka.h REQUIRED)

set(SB_VECTORS "${SB_SHARED_DIR}/vectors/frames.tsv")

# One executable per module (issue 2 §1).
function(sb_unit_test name)
  add_executable(test_${name} test_${name}.c vectors_util.c ${ARGN})
  target_include_directories(test_${name} PRIVATE ${CMOCKA_INCLUDE} ${CMAKE_CURRENT_SOURCE_DIR})
  target_link_libraries(test_${name} PRIVATE sb_app sb_core sb_proto sb_hal_stub ${CMOCKA_LIB} m)
  target_compile_definitions(test_${name} PRIVATE SB_VECTORS="${SB_VECTORS}")
  add_test(NAME unit.${name} COMMAND test_${name})
  set_tests_properties(unit.${name} PROPERTIES LABELS unit TIMEOUT 120)
endfunction()

foreach(t frame msg health_code vectors dispatch health bqueue motion app odom kin safety power core)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/test_${t}.c)
    sb_unit_test(${t})
  endif()
endforeach()

if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/bench_odom.c)
  add_executable(bench_odom bench_odom.c)
  target_link_libraries(bench_odom PRIVATE sb_core sb_proto sb_hal_stub m)
endif()

# Integration: slambase-sim on a real pty, driven by basectl.
find_package(Python3 COMPONENTS Interpreter REQUIRED)
add_test(NAME integration.pty
  COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/integration/test_pty.py
          --sim $<TARGET_FILE:slambase-sim> --basectl $<TARGET_FILE:basectl>)
set_tests_properties(integration.pty PROPERTIES LABELS integration TIMEOUT 300)
