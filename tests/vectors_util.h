/* SPDX-License-Identifier: MIT */
/* Reader for tests/vectors/frames.tsv (test code only). */
#ifndef TESTS_VECTORS_UTIL_H
#define TESTS_VECTORS_UTIL_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#define VEC_MAX_ROWS 160
#define VEC_MAX_BYTES 600

typedef struct {
    char id[32];
    char direction[16];
    char meaning[256];
    uint8_t bytes[VEC_MAX_BYTES];
    size_t len;
    char fields[1024];
} vec_row_t;

/* Loads every row of the file; returns the row count (< 0 on error). */
int vec_load(const char *path, vec_row_t *rows, int max_rows);

/* Field value of key in row, or NULL. */
const char *vec_field(const vec_row_t *r, const char *key, char *buf, size_t cap);
bool vec_has(const vec_row_t *r, const char *key);
/* Integer field (decimal or 0x hex, optional sign); false when absent. */
bool vec_int(const vec_row_t *r, const char *key, long long *out);

const vec_row_t *vec_find(const vec_row_t *rows, int n, const char *id);

#endif
