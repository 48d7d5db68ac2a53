/* SPDX-License-Identifier: MIT */
/* The configuration as text, for host tools (basectl's service commands,
 * slambase-sim's --config file, docs): key names and units, names with
 * their element index ("battery.table_mv.3", "geom.range_sensor.1.x_mm"),
 * and value bytes of the service link (config_stage.h) to and from text.
 * Text forms (docs/configuration.md): integers in decimal or 0x hex,
 * booleans 0/1/on/off/true/false/yes/no, Q8 and Q16 fields as exact
 * decimals, identity.model as its characters, binconf.blob as hex.
 * Never linked into an MCU image. */
#ifndef SB_HOST_CONFIG_TEXT_H
#define SB_HOST_CONFIG_TEXT_H

#include "slambase/config_image.h"

#define CONFIG_TEXT_MAX 48u /* longest value text (except the blob), NUL included */
#define CONFIG_NAME_MAX 40u /* longest item name, NUL included */

/* Name of a key, "#" standing for the element index, e.g. "buttons.#.code". */
const char *config_key_name(const config_key_t *k);
/* Unit or meaning of the values, e.g. "mm/s". */
const char *config_key_unit(const config_key_t *k);

/* name -> key and element (NULL if unknown). */
const config_key_t *config_key_lookup(const char *name, unsigned *elem);
/* key and element -> name, e.g. "safety.sensor.4.blocks" (cap >= CONFIG_NAME_MAX). */
void config_key_item_name(const config_key_t *k, unsigned elem, char *out, size_t cap);

/* Value bytes -> text (cap >= CONFIG_TEXT_MAX for a number, 2n + 1 for
 * the blob, n + 1 for the model). SB_ERR_LENGTH when it does not fit. */
SB_NODISCARD sb_err_t config_value_to_text(const config_key_t *k, const uint8_t *val, size_t n,
                                           char *out, size_t cap);
/* Text -> value bytes (*n of them, at most cap). Only checks that a number
 * fits 32 bits: the firmware checks the range. On error *why says why. */
SB_NODISCARD sb_err_t config_value_from_text(const config_key_t *k, const char *text,
                                             uint8_t *out, size_t cap, size_t *n,
                                             const char **why);

/* name = text as a value of the service link: the key and element of
 * name and the value bytes of text. SB_ERR_NOTFOUND (*why "unknown key")
 * for an unknown name, else as config_value_from_text. */
SB_NODISCARD sb_err_t config_item_from_text(const char *name, const char *text,
                                            const config_key_t **k, unsigned *elem,
                                            uint8_t *out, size_t cap, size_t *n,
                                            const char **why);

/* Parses and range-checks value for the item name and sets it in the
 * image; on error *why says why and nothing changes. */
SB_NODISCARD sb_err_t config_set_text(config_image_t *img, const char *name, const char *value,
                                      const char **why);

#endif
