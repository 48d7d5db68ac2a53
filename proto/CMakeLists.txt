# SPDX-License-Identifier: MIT
# sb_proto: the wire layer. libc only.
add_library(sb_proto STATIC
  frame.c
  msg.c
  health_code.c)
target_include_directories(sb_proto PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(sb_proto PRIVATE sb_warnings)
