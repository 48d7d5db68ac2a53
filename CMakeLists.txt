# SPDX-License-Identifier: MIT
cmake_minimum_required(VERSION 3.20)
project(slambase VERSION 0.1.0 LANGUAGES C)

set(CMAKE_C_STANDARD 11)
set(CMAKE_C_STANDARD_REQUIRED ON)
set(CMAKE_C_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE RelWithDebInfo CACHE STRING "Build type" FORCE)
endif()

option(SB_WERROR "Treat warnings as errors" OFF)
option(SB_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(SB_BUILD_TESTS "Build the unit and integration tests" ON)
set(SB_SHARED_DIR "${CMAKE_CURRENT_SOURCE_DIR}/../shared" CACHE PATH
    "Folder holding the normative docs/ and vectors/ (frames.tsv)")

# Firmware version: from the build, never from configuration (CF-6).
set(SB_FW_MAJOR ${PROJECT_VERSION_MAJOR})
set(SB_FW_MINOR ${PROJECT_VERSION_MINOR})
set(SB_FW_TEXT "${PROJECT_VERSION}")

if(CMAKE_CROSSCOMPILING)
  set(SB_HOST_BUILD OFF)
else()
  set(SB_HOST_BUILD ON)
endif()

# One INTERFACE target carries the warning set of style.md §12.
add_library(sb_warnings INTERFACE)
target_compile_options(sb_warnings INTERFACE
  -Wall -Wextra -Wpedantic -Wconversion -Wsign-conversion -Wshadow -Wundef
  -Wcast-align -Wdouble-promotion -Wmissing-prototypes -Wstrict-prototypes
  -Wformat=2 -Wvla)
if(SB_WERROR)
  target_compile_options(sb_warnings INTERFACE -Werror)
endif()

if(SB_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-sanitize-recover=all
                      -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()

add_subdirectory(proto)
add_subdirectory(src)
add_subdirectory(hal)

if(SB_HOST_BUILD)
  add_subdirectory(sim_host)
  if(SB_BUILD_TESTS)
    enable_testing()
    add_subdirectory(tests)
  endif()
endif()
