/* SPDX-License-Identifier: MIT */
/* Persistent configuration (behaviour.md §10, CF-1..CF-6): one key table for
 * every setting (name, range, default from settings_defaults), the versioned
 * A/B slot record with CRC-32, loading with migration and fallback, and text
 * get/set for the service interface. Pure logic: records are read where
 * they lie (the composition root maps the HAL's NVM slots) and written in
 * CONFIG_CHUNK-byte steps through a caller-given sink, so no whole record
 * is ever held in RAM. */
#ifndef SLAMBASE_CONFIG_H
#define SLAMBASE_CONFIG_H

#include "slambase/settings.h"

#define CONFIG_MAGIC 0x46434253u /* "SBCF", first byte 'S' */
#define CONFIG_SCHEMA 2u         /* 1: first layout; 2: + safety lines, buttons */
#define CONFIG_HEADER_LEN 12u    /* magic u32, schema u16, length u16, sequence u32 */
#define CONFIG_RECORD_MAX 2048u  /* header + body + crc (a full record is < 2 KiB) */
#define CONFIG_TEXT_MAX 48u      /* longest value text (except the blob) */
#define CONFIG_CHUNK 16u         /* bytes per NVM write / verify step (on the stack) */
/* The service staging's storage (config_staging_t): the staged blob grows
 * from its start, the numeric edits (CONFIG_EDIT_BYTES each) from its end.
 * 576 B hold a 507 B blob and 11 edits, the default 310 B blob and 44
 * edits, or 96 edits and no blob. */
#define CONFIG_STAGE_BYTES 576u
#define CONFIG_EDIT_BYTES 6u /* u8 table index, u8 element, u32 raw value (LE) */
#define CONFIG_NAME_MAX 40u      /* longest item name, NUL included */

typedef enum {
    CFG_T_U8,
    CFG_T_U16,
    CFG_T_U32,
    CFG_T_S32,
    CFG_T_BOOL,
    CFG_T_Q8,   /* s32 or u32 field in Q8, text as a decimal (mm, deg) */
    CFG_T_Q16,  /* u32 field in Q16, text as a decimal (um per count) */
    CFG_T_TEXT, /* char[] field */
    CFG_T_BLOB  /* the GET_BINARY_CONF blob, text as hex */
} config_type_t;

/* One row of the key table (8 bytes; the value ranges are in a table of
 * their own, each pair once, and names and units in one that only host
 * tools link). */
typedef struct {
    uint16_t offset;     /* offsetof(settings_t, ...) of element 0 */
    uint8_t id;          /* stable id in the record (u16 on the wire) */
    uint8_t type;        /* config_type_t */
    uint8_t count;       /* elements (1 = scalar) */
    uint8_t stride;      /* bytes between elements */
    int8_t count_key;    /* table index of the key holding the used element count, or -1 */
    uint8_t range_since; /* range index (bits 0-5), schema that introduced the key - 1 (bits 6-7) */
} config_key_t;

#define CONFIG_KEY_RANGES_MAX 64u

/* Range of a key's values, in raw units of the field (text, blob: length). */
int32_t config_key_min(const config_key_t *k);
int32_t config_key_max(const config_key_t *k);
/* Schema that introduced the key. */
unsigned config_key_since(const config_key_t *k);

/* The key table; n set to its length. */
const config_key_t *config_keys(size_t *n);
/* Name of a key, "#" standing for the element index, e.g. "buttons.#.code". */
const char *config_key_name(const config_key_t *k);
/* Unit or meaning of the values, e.g. "mm/s" (documentation, host tools). */
const char *config_key_unit(const config_key_t *k);

/* CRC-32, IEEE 802.3 reflected, init and final XOR 0xFFFFFFFF (CF-1):
 * "123456789" -> 0xCBF43926. Streaming: crc = config_crc32_update(
 * CONFIG_CRC_INIT, ...) over the pieces, then crc ^ CONFIG_CRC_INIT. */
#define CONFIG_CRC_INIT 0xFFFFFFFFu
uint32_t config_crc32_update(uint32_t crc, const uint8_t *p, size_t n);
uint32_t config_crc32(const uint8_t *p, size_t n);

/* Storage for a settings_t whose blob lives with it (host tools, tests). */
typedef struct {
    settings_t s;
    uint8_t blob[FRAME_ANS_BODY_MAX];
} config_image_t;

/* Defaults into an image (the blob is copied in). */
void config_image_defaults(config_image_t *img);
/* Deep copy (repoints the blob). */
void config_image_copy(config_image_t *dst, const config_image_t *src);

/* The service staging: the pending edits on top of a base configuration
 * (the running one, or the built-in defaults after RESET). Numeric values
 * are kept as a journal of (key, element, raw value); a value set back to
 * the base value leaves the journal. The model text has its own copy; the
 * staged blob and the journal share one store (CONFIG_STAGE_BYTES). */
typedef struct {
    const settings_t *base;
    uint8_t n;                        /* journal entries in use */
    bool model_set;
    bool blob_set;
    char model[12];
    bool locked;                      /* SET and RESET refused (CONFIG_WHY_LOCKED) */
    uint16_t blob_len;
    union {
        uint8_t store[CONFIG_STAGE_BYTES]; /* blob from the front, edits from the back */
        /* While locked: the running settings, when no flash image of them
         * could be used (app.c, docs/configuration.md). At boot, before the
         * service starts: where the stored record is decoded. */
        settings_t settings;
    } u;
} config_staging_t;

/* Staging with no edits on top of base. */
void config_stage_init(config_staging_t *st, const settings_t *base);

/* A configuration to read: s, with the edits of st on top when st is not
 * NULL (then s is st->base). */
typedef struct {
    const settings_t *s;
    const config_staging_t *st;
} config_view_t;

static inline config_view_t config_view_of(const settings_t *s)
{
    config_view_t v = {s, NULL};
    return v;
}
static inline config_view_t config_view_staged(const config_staging_t *st)
{
    config_view_t v = {st->base, st};
    return v;
}

/* Why a value or a configuration is refused. The firmware passes codes
 * (the service link sends them, docs/service.md); host tools print
 * config_why_text(). */
typedef enum {
    CONFIG_WHY_NONE = 0,
    CONFIG_WHY_UNKNOWN_KEY,    /* "unknown key" */
    CONFIG_WHY_RANGE,          /* "out of range" */
    CONFIG_WHY_TEXT_LEN,       /* "text length out of range" */
    CONFIG_WHY_TEXT_CHARS,     /* "text must be printable ASCII" */
    CONFIG_WHY_BLOB_LEN,       /* "blob must be 1..507 bytes" */
    CONFIG_WHY_APPEND,         /* "+= is for binconf.blob only" */
    CONFIG_WHY_NUMBER_LEN,     /* "a number is 4 bytes" */
    CONFIG_WHY_FULL,           /* "too many pending changes: commit and restart first" */
    CONFIG_WHY_FIELD,          /* "a value is out of range" */
    CONFIG_WHY_BAUD,           /* "link.baud: not a supported rate" */
    CONFIG_WHY_BATTERY_PCT,    /* "battery.error_pct must be below battery.warn_pct" */
    CONFIG_WHY_BATTERY_TABLE,  /* "battery.table_mv must be strictly increasing" */
    CONFIG_WHY_SAFETY_IDS,     /* "safety.sensor ids must be unique" */
    CONFIG_WHY_BLOB_SIZE,      /* "binconf.blob: 1..507 bytes" */
    CONFIG_WHY_BLOB_TREE,      /* "binconf.blob: malformed tree" */
    CONFIG_WHY_BLOB_IDS,       /* "binconf.blob: a sensor id is not in safety.sensors" */
    CONFIG_WHY_MOVING,         /* "wheels must be stopped" */
    CONFIG_WHY_NO_FIT,         /* "record does not fit the slot" */
    CONFIG_WHY_IO,             /* "write or verify failed" */
    CONFIG_WHY_NO_STORAGE,     /* "no storage" */
    CONFIG_WHY_LOCKED,         /* "settings run from RAM: commit and restart first" */
    CONFIG_WHY_COUNT
} config_why_t;

/* Text of a reason code ("?" when unknown). Host tools only. */
const char *config_why_text(unsigned why);

/* Range and cross checks of CF-2 on every field. Returns SB_OK, or
 * SB_ERR_RANGE with the reason in *why. config_validate gives the text. */
SB_NODISCARD sb_err_t config_view_validate(const config_view_t *v, uint8_t *why);
SB_NODISCARD sb_err_t config_validate(const settings_t *s, const char **why);

/* ---- the slot record (CF-1) ---- */

/* Where record bytes go: returns 0 on success. */
typedef int (*config_sink_fn)(void *ctx, const uint8_t *p, size_t n);

/* Streams the full slot record (header, body, CRC) of v with sequence seq
 * into sink, in pieces of at most CONFIG_CHUNK bytes. sink NULL only
 * measures. Returns the record length, 0 if the body would exceed 65535
 * bytes or the sink failed. */
size_t config_record_write(const config_view_t *v, uint32_t seq, config_sink_fn sink, void *ctx);

/* The same into a buffer; 0 if it does not fit cap. */
size_t config_record_encode(const config_image_t *img, uint32_t seq, uint8_t *out, size_t cap);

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

/* config_record_read into an image (the blob copied into it). */
config_rec_status_t config_record_decode(const uint8_t *rec, size_t n, config_image_t *img,
                                         uint32_t *seq);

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
 * readable bytes of slot i; the blob points into the slot used, as in
 * config_record_read. */
void config_load_from(const uint8_t *const rec[2], const size_t n[2], settings_t *s,
                      config_load_result_t *res);

/* config_load_from over records in memory (NULL: unreadable). */
void config_load(const uint8_t *rec_a, size_t na, const uint8_t *rec_b, size_t nb,
                 config_image_t *img, config_load_result_t *res);

/* ---- text access (service interface, host configuration file) ----
 * name is a key name with the index in place of '#', e.g.
 * "battery.table_mv.3" or "geom.range_sensor.1.x_mm"; names and values
 * are given with their length (they need no NUL). */

/* Writes up to cap - 1 characters of the value text of name from offset
 * off, NUL-terminated; *total gets the length of the whole text. */
SB_NODISCARD sb_err_t config_view_get(const config_view_t *v, const char *name, size_t nlen,
                                      size_t off, char *out, size_t cap, size_t *total);
/* The whole value text (SB_ERR_LENGTH if it does not fit cap). */
SB_NODISCARD sb_err_t config_get_text(const config_image_t *img, const char *name, char *out,
                                      size_t cap);

/* Parses and range-checks value; on error *why says why and nothing
 * changes. Edits an image in place. */
SB_NODISCARD sb_err_t config_set_text(config_image_t *img, const char *name, const char *value,
                                      const char **why);

/* Enumerates every (key, element) in order: writes "name" for item idx,
 * returns false past the end. Elements beyond a count key are skipped. */
bool config_view_item_name(const config_view_t *v, size_t idx, char *out, size_t cap);
bool config_item_name(const config_image_t *img, size_t idx, char *out, size_t cap);

/* ---- binary value access (the service link: the firmware holds no key
 * names and no text parser; host tools convert with the functions below) ----
 * Values on the link: numbers as 4 bytes little-endian (raw field bits,
 * signed fields sign-extended), identity.model as its characters,
 * binconf.blob as its bytes. */

const config_key_t *config_key_by_id(uint16_t id);

/* Item idx of the enumeration above as (record id, element). */
bool config_view_item(const config_view_t *v, size_t idx, uint16_t *id, unsigned *elem);

/* Value bytes of (id, elem) from offset off: up to cap into out, *n
 * written, *total the whole length. SB_ERR_NOTFOUND for an unknown key. */
SB_NODISCARD sb_err_t config_view_value(const config_view_t *v, uint16_t id, unsigned elem,
                                        size_t off, uint8_t *out, size_t cap, size_t *n,
                                        size_t *total);

/* Range-checks a value and puts it into the staging journal; append adds
 * bytes to the blob. On error *why says why and nothing changes;
 * SB_ERR_FULL when the journal is full. */
SB_NODISCARD sb_err_t config_stage_put(config_staging_t *st, uint16_t id, unsigned elem,
                                       const uint8_t *val, size_t n, bool append, uint8_t *why);

/* Host side: name -> key and element (NULL if unknown); key and element ->
 * name; value bytes <-> text. from_text only checks that a number fits 32
 * bits (the firmware checks the range). */
const config_key_t *config_key_lookup(const char *name, unsigned *elem);
void config_key_item_name(const config_key_t *k, unsigned elem, char *out, size_t cap);
SB_NODISCARD sb_err_t config_value_to_text(const config_key_t *k, const uint8_t *val, size_t n,
                                           char *out, size_t cap);
SB_NODISCARD sb_err_t config_value_from_text(const config_key_t *k, const char *text,
                                             uint8_t *out, size_t cap, size_t *n,
                                             const char **why);
/* config_value_from_text + config_stage_put by name. */
SB_NODISCARD sb_err_t config_stage_set(config_staging_t *st, const char *name, const char *value,
                                       bool append, const char **why);

#endif
