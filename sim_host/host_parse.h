/* SPDX-License-Identifier: MIT */
/* Small parsing helpers shared by the host programs (basectl, slambase-sim). */
#ifndef SIM_HOST_PARSE_H
#define SIM_HOST_PARSE_H

#include <errno.h>
#include <math.h>
#include <stdbool.h>
#include <stdlib.h>

/* A whole string as a finite double; false on any trailing text. */
static inline bool host_parse_double(const char *s, double *v)
{
    if (s == NULL || *s == '\0') {
        return false;
    }
    char *end = NULL;
    errno = 0;
    double x = strtod(s, &end);
    if (errno != 0 || end == s || *end != '\0' || !isfinite(x)) {
        return false;
    }
    *v = x;
    return true;
}

#endif
