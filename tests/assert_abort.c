/* SPDX-License-Identifier: MIT */
/* SB_ASSERT's handler for the module tests that link no HAL (on the host
 * the contract is: abort with file:line, style.md §3). */
#include "proto/sb_defs.h"

#include <stdio.h>
#include <stdlib.h>

void sb_assert_fail(const char *file, int line)
{
    fprintf(stderr, "SB_ASSERT failed at %s:%d\n", file, line);
    abort();
}
