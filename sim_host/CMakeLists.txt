# SPDX-License-Identifier: MIT
# Host programs: floating point, stdio and libc are allowed here.
# The human-editable configuration file is read with inih (Debian libinih-dev).
find_package(PkgConfig REQUIRED)
pkg_check_modules(INIH REQUIRED IMPORTED_TARGET inih)

add_executable(slambase-sim slambase_sim.c plant.c scenario.c sim_config.c)
target_link_libraries(slambase-sim PRIVATE sb_app sb_core sb_proto sb_hal_linux sb_warnings m
                      PkgConfig::INIH)
target_compile_definitions(slambase-sim PRIVATE _GNU_SOURCE)

file(GLOB SB_BASECTL_SRC CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/basectl*.c)
add_executable(basectl ${SB_BASECTL_SRC})
target_link_libraries(basectl PRIVATE sb_proto sb_warnings m)
target_compile_definitions(basectl PRIVATE _GNU_SOURCE)
