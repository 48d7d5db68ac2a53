# SPDX-License-Identifier: MIT
# Fuzz targets (docs/quality.md). Each fuzz_<t>.c defines
# LLVMFuzzerTestOneInput. Always built: replay_<t>, the target plus
# replay_main.c, run by CTest over the committed corpus/<t>/ and the seeds
# generated from frames.tsv (label fuzz-replay). With SB_FUZZ=ON (clang):
# fuzz_<t>, the target linked with libFuzzer.
set(SB_FUZZ_TARGETS frame msg app config)
set(SB_FUZZ_VECTORS "${SB_VECTORS}")
set(SB_FUZZ_SEEDS "${CMAKE_CURRENT_BINARY_DIR}/seeds")

find_package(Python3 COMPONENTS Interpreter)
if(Python3_FOUND AND EXISTS "${SB_FUZZ_VECTORS}")
  add_custom_command(
    OUTPUT "${SB_FUZZ_SEEDS}/.stamp"
    COMMAND ${CMAKE_COMMAND} -E rm -rf "${SB_FUZZ_SEEDS}"
    COMMAND ${Python3_EXECUTABLE} "${CMAKE_CURRENT_SOURCE_DIR}/gen_seeds.py"
            "${SB_FUZZ_VECTORS}" "${SB_FUZZ_SEEDS}"
    COMMAND ${CMAKE_COMMAND} -E touch "${SB_FUZZ_SEEDS}/.stamp"
    DEPENDS "${SB_FUZZ_VECTORS}" "${CMAKE_CURRENT_SOURCE_DIR}/gen_seeds.py"
    COMMENT "fuzz seeds from frames.tsv")
  add_custom_target(fuzz_seeds ALL DEPENDS "${SB_FUZZ_SEEDS}/.stamp")
endif()

foreach(t ${SB_FUZZ_TARGETS})
  add_executable(replay_${t} fuzz_${t}.c replay_main.c)
  target_link_libraries(replay_${t} PRIVATE sb_app sb_host_text sb_core sb_proto sb_hal_stub sb_warnings)
  add_test(NAME fuzz-replay.${t}
           COMMAND replay_${t} "${CMAKE_CURRENT_SOURCE_DIR}/corpus/${t}" "?${SB_FUZZ_SEEDS}/${t}")
  set_tests_properties(fuzz-replay.${t} PROPERTIES LABELS fuzz-replay TIMEOUT 300)
  if(SB_FUZZ)
    add_executable(fuzz_${t} fuzz_${t}.c)
    target_link_libraries(fuzz_${t} PRIVATE sb_app sb_host_text sb_core sb_proto sb_hal_stub sb_warnings)
    target_link_options(fuzz_${t} PRIVATE -fsanitize=fuzzer)
  endif()
endforeach()
if(SB_FUZZ)
  # fuzz_app's own comparisons (op decoding, its invariant checks) guide
  # nothing: no compare tracing there, as in the periodic firmware code
  # (top-level CMakeLists.txt).
  set_source_files_properties(fuzz_app.c PROPERTIES COMPILE_OPTIONS -fno-sanitize-coverage=trace-cmp)
endif()

# Extra unit tests for coverage of proto/ (issue "Quality gates" §3).
find_library(SB_FUZZ_CMOCKA_LIB cmocka)
find_path(SB_FUZZ_CMOCKA_INCLUDE cmocka.h)
file(GLOB SB_COV_TESTS RELATIVE "${CMAKE_SOURCE_DIR}/tests" "${CMAKE_SOURCE_DIR}/tests/test_cov_*.c")
if(SB_FUZZ_CMOCKA_LIB AND SB_FUZZ_CMOCKA_INCLUDE)
  foreach(src ${SB_COV_TESTS})
    get_filename_component(name ${src} NAME_WE)
    add_executable(${name} "${CMAKE_SOURCE_DIR}/tests/${src}")
    target_include_directories(${name} PRIVATE ${SB_FUZZ_CMOCKA_INCLUDE} "${CMAKE_SOURCE_DIR}/tests")
    target_link_libraries(${name} PRIVATE sb_app sb_core sb_proto sb_hal_stub sb_warnings
                          ${SB_FUZZ_CMOCKA_LIB})
    add_test(NAME unit.${name} COMMAND ${name})
    set_tests_properties(unit.${name} PROPERTIES LABELS unit TIMEOUT 120)
  endforeach()
endif()
