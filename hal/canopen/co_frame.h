/* SPDX-License-Identifier: MIT */
/* One classic CAN data frame (11-bit identifier), the type shared by the
 * CANopen master (canopen.h) and its transports: the Linux SocketCAN
 * backend and the stm32f4 bxCAN driver, whose RX and TX rings hold these
 * frames (the master reads received frames where they lie). data is word
 * aligned: a driver moves it with two word accesses. Host byte order in
 * the fields, the wire bytes in data. */
#ifndef HAL_CO_FRAME_H
#define HAL_CO_FRAME_H

#include <stdint.h>

typedef struct {
    uint16_t id;  /* 11-bit identifier */
    uint8_t dlc;  /* 0..8 */
    uint8_t rsv;  /* 0 (padding) */
    _Alignas(4) uint8_t data[8];
} co_frame_t;

_Static_assert(sizeof(co_frame_t) == 12u, "co_frame_t: 12 bytes, data at offset 4");

/* Little-endian 32-bit loads and stores of frame bytes at any alignment:
 * on a little-endian target one word access (inlined at -Os too: the
 * master and the driver use them per frame), else byte by byte. */
#if defined(__GNUC__) && defined(__BYTE_ORDER__) && __BYTE_ORDER__ == __ORDER_LITTLE_ENDIAN__
static inline __attribute__((always_inline)) uint32_t co_get_le32(const uint8_t *p)
{
    uint32_t v;
    __builtin_memcpy(&v, p, sizeof(v));
    return v;
}

static inline __attribute__((always_inline)) void co_put_le32(uint8_t *p, uint32_t v)
{
    __builtin_memcpy(p, &v, sizeof(v));
}
#else
static inline uint32_t co_get_le32(const uint8_t *p)
{
    return (uint32_t)p[0] | ((uint32_t)p[1] << 8) | ((uint32_t)p[2] << 16) |
           ((uint32_t)p[3] << 24);
}

static inline void co_put_le32(uint8_t *p, uint32_t v)
{
    p[0] = (uint8_t)v;
    p[1] = (uint8_t)(v >> 8);
    p[2] = (uint8_t)(v >> 16);
    p[3] = (uint8_t)(v >> 24);
}
#endif

/* Fills a frame from its parts (the id and dlc as given: callers mask and
 * clamp; data bytes 0..3 = lo, 4..7 = hi, little-endian). */
static inline __attribute__((always_inline)) void co_frame_fill(co_frame_t *f, uint32_t id,
                                                                uint32_t dlc, uint32_t lo,
                                                                uint32_t hi)
{
    f->id = (uint16_t)id;
    f->dlc = (uint8_t)dlc;
    f->rsv = 0u;
    co_put_le32(&f->data[0], lo);
    co_put_le32(&f->data[4], hi);
}

#endif
