/* SPDX-License-Identifier: MIT */
/* Why a configuration value or a configuration is refused. The firmware
 * passes the codes (the service link sends them as u8, docs/service.md:
 * the values are part of the interface, so new reasons go at the end);
 * host tools print config_why_text(). One list gives the codes and their
 * texts. */
#ifndef SLAMBASE_CONFIG_WHY_H
#define SLAMBASE_CONFIG_WHY_H

/* clang-format off */
#define CONFIG_WHY_LIST(X) \
    X(NONE,         "") \
    X(UNKNOWN_KEY,  "unknown key") \
    X(RANGE,        "out of range") \
    X(TEXT_LEN,     "text length out of range") \
    X(TEXT_CHARS,   "text must be printable ASCII") \
    X(BLOB_LEN,     "blob must be 1..507 bytes") \
    X(APPEND,       "+= is for binconf.blob only") \
    X(NUMBER_LEN,   "a number is 4 bytes") \
    X(FULL,         "too many pending changes: commit and restart first") \
    X(FIELD,        "a value is out of range") \
    X(BAUD,         "link.baud: not a supported rate") \
    X(BATTERY_PCT,  "battery.error_pct must be below battery.warn_pct") \
    X(BATTERY_TABLE, "battery.table_mv must be strictly increasing") \
    X(SAFETY_IDS,   "safety.sensor ids must be unique") \
    X(BLOB_SIZE,    "binconf.blob: 1..507 bytes") \
    X(BLOB_TREE,    "binconf.blob: malformed tree") \
    X(BLOB_IDS,     "binconf.blob: a sensor id is not in safety.sensors") \
    X(MOVING,       "wheels must be stopped") \
    X(NO_FIT,       "record does not fit the slot") \
    X(IO,           "write or verify failed") \
    X(NO_STORAGE,   "no storage") \
    X(LOCKED,       "settings run from RAM: commit and restart first")
/* clang-format on */

#define CONFIG_WHY_ENUM(name, text) CONFIG_WHY_##name,
typedef enum { CONFIG_WHY_LIST(CONFIG_WHY_ENUM) CONFIG_WHY_COUNT } config_why_t;
#undef CONFIG_WHY_ENUM

/* Text of a reason code ("?" when unknown). For host tools: the firmware
 * never calls it (it stays in sb_core because service_why_text() in
 * src/service.c builds on it; the MCU link drops both). */
const char *config_why_text(unsigned why);

#endif
