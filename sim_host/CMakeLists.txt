# SPDX-License-Identifier: MIT
# Host programs: floating point, stdio and libc are allowed here.
# The human-editable configuration file is read with inih (Debian libinih-dev).
find_package(PkgConfig REQUIRED)
pkg_check_modules(INIH REQUIRED IMPORTED_TARGET inih)

add_executable(slambase-sim slambase_sim.c plant.c scenario.c uart_pipe.c
                            soak.c soak_odom.c soak_stack.c sim_config.c)
target_link_libraries(slambase-sim PRIVATE sb_app sb_core sb_proto sb_hal_linux sb_warnings m
                      PkgConfig::INIH)
target_compile_definitions(slambase-sim PRIVATE _GNU_SOURCE)
# Resolve every symbol at load time: a lazy PLT binding on the first call
# of a libm function (the dock IR's atan2, after an hour of the soak) runs
# the dynamic linker on the caller's stack, 2.8 KB deep, and would show up
# as firmware stack in the soak's high-water mark (sim_host/soak_stack.c).
target_link_options(slambase-sim PRIVATE LINKER:-z,now)

file(GLOB SB_BASECTL_SRC CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/basectl*.c)
add_executable(basectl ${SB_BASECTL_SRC})
target_link_libraries(basectl PRIVATE sb_core sb_proto sb_warnings m)
target_compile_definitions(basectl PRIVATE _GNU_SOURCE)

# ---- gpio: slambase-sim --gpio chip:LABEL[,map=FILE] (hal/linux/gpio_provider.c) ----
if(TARGET sb_hal_linux_gpio)
  target_link_libraries(slambase-sim PRIVATE sb_hal_linux_gpio)
endif()
# ---- end gpio ----

# slambase-sim --motors can:IFACE, and a simulated CiA 402 drive on
# SocketCAN (docs/linux-base.md).
target_link_libraries(slambase-sim PRIVATE sb_hal_linux_can)
add_executable(slambase-drive-sim drive_sim.c)
target_link_libraries(slambase-drive-sim PRIVATE sb_hal_linux_can sb_warnings)
target_compile_definitions(slambase-drive-sim PRIVATE _GNU_SOURCE)
