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

foreach(t frame msg health_code vectors dispatch health bqueue motion app odom kin safety power core config)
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
add_test(NAME integration.service
  COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/integration/test_service.py
          --sim $<TARGET_FILE:slambase-sim> --basectl $<TARGET_FILE:basectl>)
set_tests_properties(integration.service PROPERTIES LABELS integration TIMEOUT 120)

# ---- scenarios (sim_host) ----
# Every shipped scenario runs in simulated time (label scenario); the
# basectl tool tests and the simulator benchmark live in tests/scenarios/.
file(GLOB SB_SCENARIOS CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/sim_host/scenarios/*.txt)
foreach(scn ${SB_SCENARIOS})
  get_filename_component(scn_name ${scn} NAME_WE)
  add_test(NAME scenario.${scn_name}
    COMMAND $<TARGET_FILE:slambase-sim> --scenario ${scn} --sim-time)
  set_tests_properties(scenario.${scn_name} PROPERTIES LABELS scenario TIMEOUT 120)
endforeach()
foreach(t basectl_tools teleop_pty plot_svg)
  add_test(NAME scenario.tool.${t}
    COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/scenarios/test_${t}.py
            --sim $<TARGET_FILE:slambase-sim> --basectl $<TARGET_FILE:basectl>)
  set_tests_properties(scenario.tool.${t} PROPERTIES LABELS scenario TIMEOUT 180)
endforeach()
add_test(NAME scenario.bench_sim
  COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/scenarios/bench_sim.py
          --sim $<TARGET_FILE:slambase-sim> --scenarios ${PROJECT_SOURCE_DIR}/sim_host/scenarios)
set_tests_properties(scenario.bench_sim PROPERTIES LABELS "scenario;bench" TIMEOUT 300)
# ---- end scenarios (sim_host) ----
