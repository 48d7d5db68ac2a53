# SPDX-License-Identifier: MIT
# sb_hal_api: the seam headers only.
add_library(sb_hal_api INTERFACE)
target_include_directories(sb_hal_api INTERFACE ${CMAKE_CURRENT_SOURCE_DIR}/include)

if(SB_HOST_BUILD)
  # Host fake with control knobs, for unit tests.
  add_library(sb_hal_stub STATIC stub/hal_stub.c)
  target_include_directories(sb_hal_stub PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/stub/include)
  target_link_libraries(sb_hal_stub PUBLIC sb_hal_api PRIVATE sb_warnings)

  # Linux backend: termios/pty UART, monotonic clock; motors and inputs come
  # from a provider that the program registers (simulated plant, later CAN/GPIO).
  add_library(sb_hal_linux STATIC linux/hal_linux.c)
  target_include_directories(sb_hal_linux PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/linux/include)
  target_link_libraries(sb_hal_linux PUBLIC sb_hal_api PRIVATE sb_warnings)
  target_compile_definitions(sb_hal_linux PRIVATE _GNU_SOURCE)
endif()

if(CMAKE_CROSSCOMPILING AND SB_BOARD STREQUAL "stm32f4")
  add_subdirectory(stm32f4)
endif()
