/* SPDX-License-Identifier: MIT */
#include "vectors_util.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static size_t parse_hex(const char *s, uint8_t *out, size_t cap)
{
    size_t n = 0;
    while (*s != '\0' && n < cap) {
        while (*s == ' ') {
            s++;
        }
        if (*s == '\0') {
            break;
        }
        char *end = NULL;
        unsigned long v = strtoul(s, &end, 16);
        if (end == s) {
            break;
        }
        out[n++] = (uint8_t)v;
        s = end;
    }
    return n;
}

int vec_load(const char *path, vec_row_t *rows, int max_rows)
{
    FILE *f = fopen(path, "r");
    if (f == NULL) {
        return -1;
    }
    static char line[8192];
    int n = 0;
    bool header = true;
    while (fgets(line, sizeof(line), f) != NULL && n < max_rows) {
        if (header) {
            header = false;
            continue;
        }
        line[strcspn(line, "\r\n")] = '\0';
        char *cols[5] = {0};
        char *p = line;
        for (int c = 0; c < 5; c++) {
            cols[c] = p;
            char *tab = strchr(p, '\t');
            if (tab == NULL) {
                break;
            }
            *tab = '\0';
            p = tab + 1;
        }
        if (cols[4] == NULL) {
            continue;
        }
        vec_row_t *r = &rows[n++];
        memset(r, 0, sizeof(*r));
        snprintf(r->id, sizeof(r->id), "%s", cols[0]);
        snprintf(r->direction, sizeof(r->direction), "%s", cols[1]);
        snprintf(r->meaning, sizeof(r->meaning), "%s", cols[2]);
        r->len = parse_hex(cols[3], r->bytes, sizeof(r->bytes));
        snprintf(r->fields, sizeof(r->fields), "%s", cols[4]);
    }
    fclose(f);
    return n;
}

const char *vec_field(const vec_row_t *r, const char *key, char *buf, size_t cap)
{
    size_t klen = strlen(key);
    const char *p = r->fields;
    while (*p != '\0') {
        const char *end = strchr(p, ';');
        size_t len = end != NULL ? (size_t)(end - p) : strlen(p);
        if (len > klen && strncmp(p, key, klen) == 0 && p[klen] == '=') {
            size_t vlen = len - klen - 1u;
            if (vlen >= cap) {
                vlen = cap - 1u;
            }
            memcpy(buf, p + klen + 1, vlen);
            buf[vlen] = '\0';
            return buf;
        }
        if (end == NULL) {
            break;
        }
        p = end + 1;
    }
    return NULL;
}

bool vec_has(const vec_row_t *r, const char *key)
{
    char buf[128];
    return vec_field(r, key, buf, sizeof(buf)) != NULL;
}

bool vec_int(const vec_row_t *r, const char *key, long long *out)
{
    char buf[128];
    if (vec_field(r, key, buf, sizeof(buf)) == NULL) {
        return false;
    }
    char *end = NULL;
    *out = strtoll(buf, &end, 0);
    return end != buf;
}

const vec_row_t *vec_find(const vec_row_t *rows, int n, const char *id)
{
    for (int i = 0; i < n; i++) {
        if (strcmp(rows[i].id, id) == 0) {
            return &rows[i];
        }
    }
    return NULL;
}
