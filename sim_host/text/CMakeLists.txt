# SPDX-License-Identifier: MIT
# sb_host_text: the host-only text layer (docs/architecture.md): the
# configuration's key names, units and value text, message and health
# names, hex digits. Linked by basectl, slambase-sim and the tests, never
# into an MCU image. It may use libc, stdio and floating point.
set(SB_HOST_TEXT_SOURCES
  ${CMAKE_CURRENT_SOURCE_DIR}/config_text.c
  ${CMAKE_CURRENT_SOURCE_DIR}/hex_text.c
  ${CMAKE_CURRENT_SOURCE_DIR}/msg_text.c)
set(SB_HOST_TEXT_SOURCES ${SB_HOST_TEXT_SOURCES} PARENT_SCOPE)
add_library(sb_host_text STATIC ${SB_HOST_TEXT_SOURCES})
target_include_directories(sb_host_text PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(sb_host_text PUBLIC sb_config sb_proto PRIVATE sb_warnings)
