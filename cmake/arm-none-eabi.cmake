# SPDX-License-Identifier: MIT
# Cross toolchain for Cortex-M4 with arm-none-eabi-gcc (style.md §12).
# Usage: cmake -S . -B build-arm -DCMAKE_TOOLCHAIN_FILE=cmake/arm-none-eabi.cmake
#
# Soft-float ABI on purpose: the firmware must not use floating point at all
# (behaviour.md OD-5, KI-2). With -mfloat-abi=soft any float or double that
# slips in becomes a call to an __aeabi_* helper, which tools/check_no_float.sh
# finds in the objects; no VFP instruction can be emitted.
set(CMAKE_SYSTEM_NAME Generic)
set(CMAKE_SYSTEM_PROCESSOR arm)

set(SB_ARM_TOOLCHAIN_PREFIX "arm-none-eabi-" CACHE STRING "Cross tool prefix")
set(CMAKE_C_COMPILER ${SB_ARM_TOOLCHAIN_PREFIX}gcc)
set(CMAKE_ASM_COMPILER ${SB_ARM_TOOLCHAIN_PREFIX}gcc)
# gcc-ar/gcc-ranlib: archives get the LTO symbol index (SB_LTO).
set(CMAKE_AR ${SB_ARM_TOOLCHAIN_PREFIX}gcc-ar CACHE FILEPATH "")
set(CMAKE_RANLIB ${SB_ARM_TOOLCHAIN_PREFIX}gcc-ranlib CACHE FILEPATH "")
set(CMAKE_OBJCOPY ${SB_ARM_TOOLCHAIN_PREFIX}objcopy CACHE FILEPATH "")
set(CMAKE_OBJDUMP ${SB_ARM_TOOLCHAIN_PREFIX}objdump CACHE FILEPATH "")
set(CMAKE_SIZE ${SB_ARM_TOOLCHAIN_PREFIX}size CACHE FILEPATH "")

# No OS to link a test program against: try_compile builds a static library.
set(CMAKE_TRY_COMPILE_TARGET_TYPE STATIC_LIBRARY)

set(SB_ARM_CPU_FLAGS "-mcpu=cortex-m4 -mthumb -mfloat-abi=soft")
set(CMAKE_C_FLAGS_INIT
    "${SB_ARM_CPU_FLAGS} -ffreestanding -ffunction-sections -fdata-sections")
set(CMAKE_ASM_FLAGS_INIT "${SB_ARM_CPU_FLAGS}")
set(CMAKE_EXE_LINKER_FLAGS_INIT "${SB_ARM_CPU_FLAGS} -Wl,--gc-sections --specs=nano.specs")

set(CMAKE_EXECUTABLE_SUFFIX_C .elf)
set(CMAKE_EXECUTABLE_SUFFIX_ASM .elf)

# Look for libraries and headers in the target sysroot only; programs on the host.
set(CMAKE_FIND_ROOT_PATH_MODE_PROGRAM NEVER)
set(CMAKE_FIND_ROOT_PATH_MODE_LIBRARY ONLY)
set(CMAKE_FIND_ROOT_PATH_MODE_INCLUDE ONLY)
set(CMAKE_FIND_ROOT_PATH_MODE_PACKAGE ONLY)
