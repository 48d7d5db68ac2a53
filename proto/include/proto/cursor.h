/* SPDX-License-Identifier: MIT */
/* Bounded little-endian cursors with a sticky ok flag (style.md §1).
 * Reading past the end yields zeros and clears ok; writing past the end
 * writes nothing and clears ok. Check ok (and left == 0 where the length
 * must be exact) once at the end. */
#ifndef PROTO_CURSOR_H
#define PROTO_CURSOR_H

#include "proto/sb_defs.h"

#include <string.h>

typedef struct {
    const uint8_t *p; /* next byte to read */
    size_t left;      /* bytes left */
    bool ok;          /* false once any read ran past the end */
} cur_r_t;

typedef struct {
    uint8_t *p;  /* next byte to write */
    size_t left; /* room left */
    size_t used; /* bytes written so far */
    bool ok;     /* false once any write did not fit */
} cur_w_t;

/* Little-endian loads and stores at any alignment. */
#if defined(__GNUC__) && defined(__BYTE_ORDER__) && __BYTE_ORDER__ == __ORDER_LITTLE_ENDIAN__
/* A little-endian target: one (unaligned) word access, even freestanding. */
static inline uint32_t sb_get_le32(const uint8_t *p)
{
    uint32_t v;
    __builtin_memcpy(&v, p, sizeof(v));
    return v;
}

static inline void sb_put_le32(uint8_t *p, uint32_t v)
{
    __builtin_memcpy(p, &v, sizeof(v));
}

static inline uint16_t sb_get_le16(const uint8_t *p)
{
    uint16_t v;
    __builtin_memcpy(&v, p, sizeof(v));
    return v;
}

static inline void sb_put_le16(uint8_t *p, uint16_t v)
{
    __builtin_memcpy(p, &v, sizeof(v));
}
#else
static inline uint32_t sb_get_le32(const uint8_t *p)
{
    return (uint32_t)p[0] | ((uint32_t)p[1] << 8) | ((uint32_t)p[2] << 16) |
           ((uint32_t)p[3] << 24);
}

static inline void sb_put_le32(uint8_t *p, uint32_t v)
{
    p[0] = (uint8_t)(v & 0xFFu);
    p[1] = (uint8_t)((v >> 8) & 0xFFu);
    p[2] = (uint8_t)((v >> 16) & 0xFFu);
    p[3] = (uint8_t)(v >> 24);
}

static inline uint16_t sb_get_le16(const uint8_t *p)
{
    return (uint16_t)((uint16_t)p[0] | (uint16_t)((uint16_t)p[1] << 8));
}

static inline void sb_put_le16(uint8_t *p, uint16_t v)
{
    p[0] = (uint8_t)(v & 0xFFu);
    p[1] = (uint8_t)(v >> 8);
}
#endif

static inline cur_r_t cur_r_init(const uint8_t *p, size_t n)
{
    cur_r_t c = {p, n, p != NULL || n == 0};
    if (p == NULL) {
        c.left = 0;
    }
    return c;
}

static inline cur_w_t cur_w_init(uint8_t *p, size_t cap)
{
    cur_w_t c = {p, p != NULL ? cap : 0, 0, true};
    return c;
}

static inline uint8_t cur_u8(cur_r_t *c)
{
    if (c->left < 1u) {
        c->ok = false;
        c->left = 0;
        return 0;
    }
    uint8_t v = c->p[0];
    c->p += 1;
    c->left -= 1u;
    return v;
}

static inline uint16_t cur_u16(cur_r_t *c)
{
    if (c->left < 2u) {
        c->ok = false;
        c->left = 0;
        return 0;
    }
    uint16_t v = (uint16_t)((uint16_t)c->p[0] | (uint16_t)((uint16_t)c->p[1] << 8));
    c->p += 2;
    c->left -= 2u;
    return v;
}

static inline uint32_t cur_u32(cur_r_t *c)
{
    if (c->left < 4u) {
        c->ok = false;
        c->left = 0;
        return 0;
    }
    uint32_t v = (uint32_t)c->p[0] | ((uint32_t)c->p[1] << 8) | ((uint32_t)c->p[2] << 16) |
                 ((uint32_t)c->p[3] << 24);
    c->p += 4;
    c->left -= 4u;
    return v;
}

static inline int32_t cur_s32(cur_r_t *c)
{
    return (int32_t)cur_u32(c);
}

/* Copies n bytes into dst (zeros when short). */
static inline void cur_bytes(cur_r_t *c, uint8_t *dst, size_t n)
{
    for (size_t i = 0; i < n; i++) {
        dst[i] = cur_u8(c);
    }
}

static inline void cur_skip(cur_r_t *c, size_t n)
{
    if (c->left < n) {
        c->ok = false;
        c->left = 0;
        return;
    }
    c->p += n;
    c->left -= n;
}

/* Room for n bytes checked once: returns where to write them (and counts
 * them as written), or NULL and clears ok when they do not fit. */
static inline uint8_t *cur_w_take(cur_w_t *c, size_t n)
{
    if (c->left < n) {
        c->ok = false;
        return NULL;
    }
    uint8_t *p = c->p;
    c->p += n;
    c->left -= n;
    c->used += n;
    return p;
}

static inline void cur_put_u8(cur_w_t *c, uint8_t v)
{
    if (c->left < 1u) {
        c->ok = false;
        return;
    }
    c->p[0] = v;
    c->p += 1;
    c->left -= 1u;
    c->used += 1u;
}

static inline void cur_put_u16(cur_w_t *c, uint16_t v)
{
    cur_put_u8(c, (uint8_t)(v & 0xFFu));
    cur_put_u8(c, (uint8_t)(v >> 8));
}

static inline void cur_put_u32(cur_w_t *c, uint32_t v)
{
    cur_put_u8(c, (uint8_t)(v & 0xFFu));
    cur_put_u8(c, (uint8_t)((v >> 8) & 0xFFu));
    cur_put_u8(c, (uint8_t)((v >> 16) & 0xFFu));
    cur_put_u8(c, (uint8_t)(v >> 24));
}

static inline void cur_put_s32(cur_w_t *c, int32_t v)
{
    cur_put_u32(c, (uint32_t)v);
}

/* n bytes in one copy; nothing written (ok cleared) when they do not fit. */
static inline void cur_put_bytes(cur_w_t *c, const uint8_t *src, size_t n)
{
    uint8_t *p = cur_w_take(c, n);
    if (p != NULL && n > 0u) {
        memcpy(p, src, n);
    }
}

static inline void cur_put_zeros(cur_w_t *c, size_t n)
{
    for (size_t i = 0; i < n; i++) {
        cur_put_u8(c, 0);
    }
}

/* char[n] field: at most n-1 printable characters of s (non-printable ones
 * become '?'), then NUL padding to exactly n bytes (protocol.md §0). */
static inline void cur_put_text(cur_w_t *c, const char *s, size_t n)
{
    size_t i = 0;
    if (s != NULL) {
        for (; i + 1u < n && s[i] != '\0'; i++) {
            uint8_t ch = (uint8_t)s[i];
            cur_put_u8(c, (ch >= 0x20u && ch <= 0x7Eu) ? ch : (uint8_t)'?');
        }
    }
    cur_put_zeros(c, n - i);
}

/* Reads a char[n] field into dst (n bytes, always NUL-terminated). */
static inline void cur_text(cur_r_t *c, char *dst, size_t n)
{
    for (size_t i = 0; i < n; i++) {
        dst[i] = (char)cur_u8(c);
    }
    if (n > 0u) {
        dst[n - 1u] = '\0';
    }
}

#endif
