/* SPDX-License-Identifier: MIT */
/* Persistent configuration (behaviour.md §10, CF-1..CF-6): one key table for
 * every setting (name, unit, range, default from settings_defaults), the
 * versioned A/B slot record with CRC-32, loading with migration and
 * fallback, and text get/set for the service interface. Pure logic: the
 * composition root moves the bytes to and from the HAL's NVM. */
#ifndef SLAMBASE_CONFIG_H
#define SLAMBASE_CONFIG_H

#include "slambase/settings.h"

#define CONFIG_MAGIC 0x46434253u /* "SBCF", first byte 'S' */
#define CONFIG_SCHEMA 2u         /* 1: first layout; 2: + safety lines, buttons */
#define CONFIG_HEADER_LEN 12u    /* magic u32, schema u16, length u16, sequence u32 */
#define CONFIG_RECORD_MAX 2048u  /* header + body + crc */
#define CONFIG_TEXT_MAX 48u      /* longest value text (except the blob) */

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

typedef struct {
    uint16_t id;          /* stable id in the record */
    const char *name;     /* "#" stands for the element index */
    uint8_t type;         /* config_type_t */
    uint8_t count;        /* elements (1 = scalar) */
    uint16_t offset;      /* offsetof(settings_t, ...) of element 0 */
    uint16_t stride;      /* bytes between elements */
    int64_t min;          /* range, raw units of the field */
    int64_t max;
    const char *unit;
    uint8_t since_schema; /* schema that introduced the key */
    int16_t count_key;    /* index of the key holding the used element count, or -1 */
} config_key_t;

/* The key table; n set to its length. */
const config_key_t *config_keys(size_t *n);

/* CRC-32, IEEE 802.3 reflected, init and final XOR 0xFFFFFFFF (CF-1):
 * "123456789" -> 0xCBF43926. */
uint32_t config_crc32(const uint8_t *p, size_t n);

/* Storage for a settings_t whose blob lives with it. */
typedef struct {
    settings_t s;
    uint8_t blob[FRAME_ANS_BODY_MAX];
} config_image_t;

/* Defaults into an image (the blob is copied in). */
void config_image_defaults(config_image_t *img);
/* Deep copy (repoints the blob). */
void config_image_copy(config_image_t *dst, const config_image_t *src);

/* Range and cross checks of CF-2 on every field. Returns SB_OK, or
 * SB_ERR_RANGE with the first offending key name in *why (static text). */
SB_NODISCARD sb_err_t config_validate(const settings_t *s, const char **why);

/* Writes a full slot record (header, body, CRC) of img with sequence seq.
 * Returns its length, 0 if it does not fit cap. */
size_t config_record_encode(const config_image_t *img, uint32_t seq, uint8_t *out, size_t cap);

typedef enum {
    CONFIG_REC_OK = 0,       /* valid, current or migrated schema */
    CONFIG_REC_EMPTY,        /* erased / no magic */
    CONFIG_REC_CORRUPT,      /* bad length or CRC, or malformed body */
    CONFIG_REC_NEWER,        /* newer or unknown schema (invalid, CF-2) */
    CONFIG_REC_RANGE         /* intact, but a field is out of range (CF-2) */
} config_rec_status_t;

/* Decodes a slot record into img (starting from defaults, so keys absent
 * from an older schema keep their defaults). *seq gets the sequence.
 * With CONFIG_REC_RANGE, img holds the record with each offending field
 * reset to its default (field-by-field salvage). */
config_rec_status_t config_record_decode(const uint8_t *rec, size_t n, config_image_t *img,
                                         uint32_t *seq);

typedef struct {
    bool valid;            /* a slot was fully valid */
    bool salvaged;         /* no valid slot; an intact one was used field by field */
    uint8_t slot;          /* slot used (0 = A, 1 = B) when valid or salvaged */
    uint32_t seq;          /* its sequence */
    config_rec_status_t status[2];
} config_load_result_t;

/* CF-2 / CF-3: picks the valid slot with the higher sequence (wrap-safe);
 * otherwise salvages an intact record field by field; otherwise defaults.
 * rec_a/rec_b may be NULL (unreadable). */
void config_load(const uint8_t *rec_a, size_t na, const uint8_t *rec_b, size_t nb,
                 config_image_t *img, config_load_result_t *res);

/* CF-3: the speed limits while running on defaults. */
void config_apply_safe_limits(settings_t *s);

/* Text access for the service interface and the host config file.
 * name is a key name with the index in place of '#', e.g.
 * "battery.table_mv.3" or "geom.range_sensor.1.x_mm". */
SB_NODISCARD sb_err_t config_get_text(const config_image_t *img, const char *name, char *out,
                                      size_t cap);
/* Parses and range-checks value; on error *why says why. The image is
 * unchanged on error. */
SB_NODISCARD sb_err_t config_set_text(config_image_t *img, const char *name, const char *value,
                                      const char **why);

/* Enumerates every (key, element) in order: writes "name" for item idx,
 * returns false past the end. Elements beyond a count key are skipped. */
bool config_item_name(const config_image_t *img, size_t idx, char *out, size_t cap);

#endif
