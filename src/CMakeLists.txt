# SPDX-License-Identifier: MIT
# sb_core: pure logic. Links sb_proto; has no HAL include path on purpose.
add_library(sb_core STATIC
  core.c
  dispatch.c
  health.c
  bqueue.c
  motion.c
  power.c
  sensors.c
  safety.c
  settings.c
  settings_blob.c
  config.c
  service.c
  buttons.c
  odom.c
  kin.c
  sb_div.c)
target_include_directories(sb_core PUBLIC ${CMAKE_SOURCE_DIR}/include)
target_link_libraries(sb_core PUBLIC sb_proto PRIVATE sb_warnings)
target_compile_definitions(sb_core PRIVATE
  SB_FW_MAJOR=${SB_FW_MAJOR} SB_FW_MINOR=${SB_FW_MINOR} SB_FW_TEXT="${SB_FW_TEXT}")

# sb_app: the composition root (app.c, and link.c: one UART link each),
# the only caller of the HAL.
add_library(sb_app STATIC app.c link.c)
target_link_libraries(sb_app PUBLIC sb_core sb_hal_api PRIVATE sb_warnings)
