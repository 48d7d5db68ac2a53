/* SPDX-License-Identifier: MIT */
/* The versioned slot record (behaviour.md §10 CF-1..CF-3,
 * docs/configuration.md): its layout and CRC-32, streamed writing,
 * reading in place with migration and field-by-field salvage, and the
 * choice of slot A or B at boot. Pure logic: records are read where they
 * lie (the composition root maps the HAL's NVM slots) and written in
 * CONFIG_CHUNK-byte steps through a caller-given sink, so no whole record
 * is ever held in RAM.
 *
 * Layout: header (magic u32, schema u16, body length u16, sequence u32),
 * body of entries (u16 id, u8 element, u16 length, value), CRC-32 u32 over
 * header and body; all little-endian. */
#ifndef SLAMBASE_CONFIG_RECORD_H
#define SLAMBASE_CONFIG_RECORD_H

#include "slambase/config_stage.h"

#define CONFIG_MAGIC 0x46434253u /* "SBCF", first byte 'S' */
#define CONFIG_HEADER_LEN 12u    /* magic u32, schema u16, length u16, sequence u32 */
#define CONFIG_RECORD_MAX 2048u  /* header + body + crc (a full record is < 2 KiB) */
#define CONFIG_CHUNK 16u         /* bytes per NVM write / verify step (on the stack) */

/* CRC-32, IEEE 802.3 reflected, init and final XOR 0xFFFFFFFF (CF-1):
 * "123456789" -> 0xCBF43926. Streaming: crc = config_crc32_update(
 * CONFIG_CRC_INIT, ...) over the pieces, then crc ^ CONFIG_CRC_INIT. */
#define CONFIG_CRC_INIT 0xFFFFFFFFu
uint32_t config_crc32_update(uint32_t crc, const uint8_t *p, size_t n);
uint32_t config_crc32(const uint8_t *p, size_t n);

/* ---- writing ---- */

/* Where record bytes go: returns 0 on success. */
typedef int (*config_sink_fn)(void *ctx, const uint8_t *p, size_t n);

/* Streams the full slot record (header, body, CRC) of v with sequence seq
 * into sink, in pieces of at most CONFIG_CHUNK bytes. sink NULL only
 * measures. Returns the record length, 0 if the body would exceed 65535
 * bytes or the sink failed. */
size_t config_record_write(const config_view_t *v, uint32_t seq, config_sink_fn sink, void *ctx);

/* ---- reading ---- */

typedef enum {
    CONFIG_REC_OK = 0,       /* valid, current or migrated schema */
    CONFIG_REC_EMPTY,        /* erased / no magic / unreadable */
    CONFIG_REC_CORRUPT,      /* bad length or CRC, or malformed body */
    CONFIG_REC_NEWER,        /* newer or unknown schema (invalid, CF-2) */
    CONFIG_REC_RANGE         /* intact, but a field is out of range (CF-2) */
} config_rec_status_t;

/* Records are read where they lie: rec points at n readable bytes (a
 * memory-mapped slot, or a buffer; NULL: unreadable), nothing is copied.
 *
 * First pass: header, CRC over header and body, and the entry structure.
 * Returns CONFIG_REC_OK for an intact record (its fields are not
 * range-checked yet), and *seq. */
config_rec_status_t config_record_check(const uint8_t *rec, size_t n, uint32_t *seq);

/* Both passes: checks the record and applies it onto the built-in defaults
 * in *s (keys absent from an older schema keep their defaults). The blob
 * points into rec. With CONFIG_REC_RANGE, *s holds the record with each
 * offending field at its default (field-by-field salvage); with other
 * failures *s holds the defaults. */
config_rec_status_t config_record_read(const uint8_t *rec, size_t n, settings_t *s,
                                       uint32_t *seq);

/* ---- the slot to boot from ---- */

typedef struct {
    bool valid;        /* a slot was fully valid */
    bool salvaged;     /* no valid slot; an intact one was used field by field */
    uint8_t slot;      /* slot used (0 = A, 1 = B) when valid or salvaged */
    uint8_t status[2]; /* config_rec_status_t; OK or RANGE of a slot not decoded: its first pass */
    uint16_t rec_len;  /* record bytes (header, body, CRC) of the slot used */
    uint32_t seq;      /* its sequence */
} config_load_result_t;

/* CF-2 / CF-3: picks the valid slot with the higher sequence (wrap-safe);
 * otherwise salvages an intact record field by field; otherwise defaults.
 * Decodes straight into *s (no candidate copies): the newest intact slot
 * first, the older one only if the newer is not valid. rec[i] holds n[i]
 * readable bytes of slot i (NULL: unreadable); the blob points into the
 * slot used, as in config_record_read. */
void config_load_from(const uint8_t *const rec[2], const size_t n[2], settings_t *s,
                      config_load_result_t *res);

#endif
