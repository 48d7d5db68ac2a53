/* SPDX-License-Identifier: MIT */
/* Interchip frames (protocol.md §2, §4, §5): deframer and framer.
 *
 * The deframer implements the receiver of §4: states HUNT/LENGTH/BODY/CHECK,
 * resynchronisation rules R1-R5 with re-examination from the byte after a
 * rejected FLAG, the inter-byte timeout, and the pending-error rules of §4.4.
 * It never blocks and never allocates. Time is given, never fetched.
 * Calling context: one loop context only (TM-4). */
#ifndef PROTO_FRAME_H
#define PROTO_FRAME_H

#include "proto/sb_defs.h"

#define FRAME_FLAG_SHORT 0x10u
#define FRAME_FLAG_LONG 0x50u
#define FRAME_SHORT_LEN_MAX 255u  /* any u8 except 0 */
#define FRAME_LONG_LEN_MAX 509u   /* §4.1 */
#define FRAME_MAX_SIZE 513u       /* long frame with LEN 509 */
#define FRAME_ANS_BODY_MAX 507u   /* §5: ANS body, LEN <= 508, frame <= 512 */
#define FRAME_ANS_OVERHEAD 5u     /* FLAG, LEN(2), status, CHK */

/* CMD / status codes (§3). */
#define FRAME_CMD_SYNC 0x00u
#define FRAME_CMD_ECHO 0x01u
#define FRAME_CMD_ANS 0x02u
#define FRAME_CMD_ANS_RXERR 0x03u
#define FRAME_CMD_CTRL_BUS 0xF8u

/* Error codes carried in ANS_RXERR (§3). Exactly one per error frame. */
#define SB_ERR_CODE_LIST(X)              \
    X(NOT_SYNC_PKT, 0x0010u)             \
    X(SIZE_OVERFLOW, 0x0020u)            \
    X(CHECKSUM_FAIL, 0x0040u)            \
    X(NOT_SUPPORT, 0x8000u)              \
    X(BAD_CMD, 0x8001u)                  \
    X(OPERATION_FAIL, 0x8002u)

#define SB_ERR_CODE_ENUM(name, val) FRAME_ERR_##name = (val),
typedef enum { FRAME_ERR_NONE = 0, SB_ERR_CODE_LIST(SB_ERR_CODE_ENUM) } frame_err_t;
#undef SB_ERR_CODE_ENUM

/* Name of an error code, "?" when unknown. */
const char *frame_err_name(uint16_t code);

/* One accepted frame: a view of its bytes where they were received, inside
 * the receiver's storage (no copy). Valid until frame_rx_pop, or until the
 * storage is next compacted (frame_rx_shifted) when the caller copied the
 * struct itself (the receiver's own slot follows the bytes). */
typedef struct {
    const uint8_t *raw;          /* FLAG ... CHK */
    uint16_t raw_len;            /* LEN + 3 (short) or LEN + 4 (long) */
    uint16_t len;                /* LEN field: CMD + payload */
    uint8_t flag;                /* FRAME_FLAG_SHORT or FRAME_FLAG_LONG */
    uint8_t cmd;
    uint32_t rx_ms;              /* time its CHK byte was taken in */
} frame_t;

/* Payload (bytes after CMD) of a stored frame, and its length (LEN - 1). */
static inline const uint8_t *frame_payload(const frame_t *f)
{
    return &f->raw[f->raw_len - f->len]; /* FLAG, LEN (1 or 2), CMD */
}
static inline size_t frame_payload_len(const frame_t *f)
{
    return (size_t)f->len - 1u;
}

/* Link counters (behaviour.md LK-1). All saturate at UINT32_MAX. */
typedef struct {
    uint32_t frames_accepted;
    uint32_t bytes_discarded;   /* R1: non-flag bytes while hunting */
    uint32_t size_overflows;    /* R2 */
    uint32_t checksum_fails;    /* R3 */
    uint32_t truncations;       /* R4 */
    uint32_t errors_cancelled;  /* §4.4 rule 2 */
    uint32_t errors_reported;   /* error frames handed out by frame_rx_take_error */
    uint32_t frames_dropped;    /* §4.5: no free frame slot */
} frame_rx_stats_t;

#define FRAME_RX_SLOTS 2u /* §4.1: >= 2 completed frames awaiting processing */
/* Re-examination budget per frame_rx_poll/commit call, in bytes examined. R5 asks
 * for >= 64 per pass; the bound keeps a pass short on the MCU. */
#define FRAME_RX_BUDGET 1024u
/* Receive storage, given by the caller (frame_rx_init): completed frames
 * stay where they were received (the two frame buffers of §4.1 with no
 * copy), followed by the current candidate. The receiver takes frames of
 * up to cap / 2 bytes (at most FRAME_MAX_SIZE), so one completed frame plus
 * a candidate of any size always fit, and a completing frame never waits
 * for room while only one frame is pending. A LEN announcing a larger frame
 * is invalid on that link (R2, SIZE_OVERFLOW). */
#define FRAME_RX_STORAGE(frame_max) (2u * (frame_max))
/* Storage of a link taking every frame of §4.1 (the Core link). */
#define FRAME_RX_BUF_SIZE FRAME_RX_STORAGE(FRAME_MAX_SIZE)
#define FRAME_RX_STORAGE_MIN 16u
/* TM-4: the storage doubles as the receive ring of >= 1024 bytes: the
 * driver appends to it directly (see "Input" below). */
_Static_assert(FRAME_RX_BUF_SIZE >= 1024u, "TM-4: receive ring >= 1024 bytes");

typedef struct {
    uint8_t *buf;                    /* the caller's storage */
    uint16_t cap;                    /* its size */
    uint16_t frame_max;              /* largest frame taken: cap / 2, <= FRAME_MAX_SIZE */
    uint16_t len_max;                /* largest valid LEN: frame_max - 4 (R2) */
    uint16_t cand;                   /* FLAG of the current candidate; == pos in HUNT */
    uint16_t pos;                    /* next byte to examine */
    uint16_t end;                    /* one past the last buffered byte */
    uint16_t total;                  /* candidate frame size once LEN is known, else 0 */
    uint16_t budget;                 /* bytes left to examine in this call */
    uint16_t idle_end;               /* see idle */
    uint8_t x;                       /* running XOR of buf[cand, pos) */
    bool idle;                       /* the line went quiet after buf[idle_end - 1]:
                                        a candidate open there is truncated */
    bool rescan_pending;             /* bytes wait to be examined (budget, slots) */
    bool blocked;                    /* a complete candidate waits for a free slot */
    bool have_rx;                    /* a byte was ever received */
    uint32_t last_rx_ms;             /* time of the last received byte */
    uint32_t byte_timeout_ms;        /* T_byte */
    uint16_t pending_err;            /* §4.4: highest-priority pending code or 0 */
    uint8_t slot_head;
    uint8_t slot_count;
    frame_t slot[FRAME_RX_SLOTS];
    frame_rx_stats_t stats;
} frame_rx_t;

/* Resets the receiver to HUNT with empty buffers and zero counters, on the
 * storage buf[0, cap) (FRAME_RX_STORAGE_MIN <= cap <= UINT16_MAX; it stays
 * the caller's and must outlive rx). Frames of up to cap / 2 bytes (at most
 * FRAME_MAX_SIZE) are taken: FRAME_RX_BUF_SIZE takes every frame of §4.1.
 * byte_timeout_ms is T_byte (link.byte_timeout_ms, 2-100). */
void frame_rx_init(frame_rx_t *rx, uint8_t *buf, size_t cap, uint32_t byte_timeout_ms);

/* ---- Input: one path, the firmware's ----
 * A UART driver appends received bytes to buf itself (hal_uart_rx_attach,
 * from its interrupt), behind the bytes it appended before; the receiver
 * never moves them on its own. Every loop pass the caller (the link
 * module, slambase/link.h) first moves the storage when
 * frame_rx_compactable says so (the driver drops the leading bytes, then
 * frame_rx_shifted), then claims the bytes appended since the last pass
 * and hands them over with frame_rx_commit. */

/* How many leading bytes of buf are no longer needed, when moving the rest
 * to the front is worth it now (nothing held, so only bytes not yet
 * examined move, or room at the end below a maximum frame); else 0. */
static SB_HOT_INLINE size_t frame_rx_compactable(const frame_rx_t *rx)
{
    if (rx->slot_count == 0u) {
        if (rx->cand == rx->end) {
            return rx->end; /* nothing held: start again at the front (cheap) */
        }
        return (size_t)(rx->cap - rx->end) >= rx->frame_max ? 0u : rx->cand;
    }
    if ((size_t)(rx->cap - rx->end) >= rx->frame_max) {
        return 0;
    }
    return (size_t)(rx->slot[rx->slot_head].raw - rx->buf);
}
/* The caller dropped buf[0, from) (from <= frame_rx_compactable) and moved
 * the rest to the front: the receiver's positions and views follow. */
void frame_rx_shifted(frame_rx_t *rx, size_t from);

/* Takes the n bytes (n may be 0) that the driver appended at buf[end],
 * received at now_ms. Every byte is taken: bytes that cannot be examined
 * yet (all frame slots full, or a re-examination still pending) wait in
 * the storage, where they already are, and are examined by later polls
 * and pops. The gap check and any pending re-examination run first, on
 * the bytes held before (R4: the byte that ends a gap comes after it).
 * Bounded: O(n + FRAME_RX_BUDGET). */
void frame_rx_commit(frame_rx_t *rx, size_t n, uint32_t now_ms);

/* The caller did not run for a while (a stalled host process) and has
 * bytes to commit that may have arrived at any time since: restarts the
 * inter-byte timer at now so the stall is not taken for a line gap. Never
 * needed on an MCU whose loop runs every few ms. A real truncation is
 * still caught by the checksum (R3) and re-examination. */
void frame_rx_resume(frame_rx_t *rx, uint32_t now_ms);

/* Advances the inter-byte timeout and any pending re-examination.
 * Call every loop pass. Bounded by FRAME_RX_BUDGET bytes examined. */
void frame_rx_poll_work(frame_rx_t *rx, uint32_t now_ms);
static SB_HOT_INLINE void frame_rx_poll(frame_rx_t *rx, uint32_t now_ms)
{
    if (rx->cand != rx->end || rx->rescan_pending) {
        frame_rx_poll_work(rx, now_ms); /* else nothing to time out or examine */
    }
}

/* The oldest completed frame, or NULL. Valid until frame_rx_pop. */
static inline const frame_t *frame_rx_peek(const frame_rx_t *rx)
{
    return rx->slot_count > 0u ? &rx->slot[rx->slot_head] : NULL;
}
/* Releases the oldest completed frame (none: nothing happens). */
void frame_rx_pop(frame_rx_t *rx);

/* §4.4 rule 3: returns the error code to report (and clears it) once the
 * receiver is in HUNT with nothing to re-examine, no completed frame is
 * waiting, and no byte has arrived for T_byte; otherwise 0. */
uint16_t frame_rx_take_error(frame_rx_t *rx, uint32_t now_ms);

/* True while bytes of an unfinished candidate are buffered. */
bool frame_rx_busy(const frame_rx_t *rx);

/* XOR of n bytes (CHK rule, §2). */
uint8_t frame_xor(const uint8_t *p, size_t n);

/* Framer: writes a long answer frame (status 0x02 or 0x03, then body) into
 * out. Returns the frame size, or 0 if the body exceeds FRAME_ANS_BODY_MAX or
 * the frame does not fit cap. */
size_t frame_encode_answer(uint8_t *out, size_t cap, uint8_t status, const uint8_t *body,
                           size_t body_len);

/* Writes an ANS_RXERR frame carrying one error code (7 bytes). */
size_t frame_encode_error(uint8_t *out, size_t cap, uint16_t code);

/* Writes a request frame (short when long_form is false; payload <= 254 then,
 * <= 508 for long). Returns size or 0 if it does not fit. */
size_t frame_encode(uint8_t *out, size_t cap, bool long_form, uint8_t cmd, const uint8_t *payload,
                    size_t payload_len);

/* Finishes a long answer frame built in place: out[4..4+body_len) holds the
 * body already; writes FLAG, LEN, status and CHK. Returns size or 0. */
size_t frame_finish_answer(uint8_t *out, size_t cap, uint8_t status, size_t body_len);
/* The same, with the XOR of the body already known (a codec that computed
 * it from the values it stored), so the body is not read again. */
size_t frame_finish_answer_xor(uint8_t *out, size_t cap, uint8_t status, size_t body_len,
                               uint8_t body_xor);

#endif
