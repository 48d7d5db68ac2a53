/* SPDX-License-Identifier: MIT */
/* Compile-time capacities, checked once here (style.md §6). */
#ifndef SLAMBASE_SB_CONFIG_H
#define SLAMBASE_SB_CONFIG_H

#include "proto/frame.h"

#define SB_CONTROL_PERIOD_MS 10u  /* TM-1 */
#define SB_HEALTH_PERIOD_MS 100u  /* TM-3 */
#define SB_HEALTH_LIST_MAX 32u    /* HE-2 */
#define SB_BQ_SLOTS 8u            /* BQ-2 */
/* Capacity of safety.sensors[]. CF-5 gives the key 32 elements, as many as
 * there are bit positions (ids 0..31); a board with fewer input lines can
 * wire no more sensors than it has lines and sets its own capacity (the
 * STM32F4 board: 8, SB_SAFETY_SENSORS in CMake). A configuration with more
 * sensors than the capacity is refused (CF-2). Every translation unit of a
 * build must see the same value: set it for the whole build, never per file. */
#ifndef SB_SAFETY_SENSORS_MAX
#define SB_SAFETY_SENSORS_MAX 32u
#endif
/* Conditions tracked at once (listed or active), each (category, instance)
 * at most once. The firmware raises at most 18 + SB_SAFETY_SENSORS_MAX
 * distinct ones: 11 single entries, drive offline / motor alarm / encoder
 * fault per wheel (6), sensor board 0, and per configured safety sensor its
 * bumper-stuck or cliff-fault entry (ids unique). At 8 sensors (the STM32F4
 * board) that is 26: the 32 entries HE-2 lists never overflow
 * (unit.capacity). With more sensors, 48. */
#if SB_SAFETY_SENSORS_MAX + 18u <= 32u
#define SB_HEALTH_CONDS_MAX 32u
#else
#define SB_HEALTH_CONDS_MAX 48u
#endif
#define SB_RANGE_SENSORS_MAX 8u   /* geom.range_sensors[8] */
#define SB_INPUTS_MAX 32u         /* digital input lines */
#define SB_SNAPSHOT_MAX_AGE_MS 2000u /* HE-5 */

#if SB_CONTROL_PERIOD_MS < 5u || SB_CONTROL_PERIOD_MS > 20u
#error "SB_CONTROL_PERIOD_MS must be within 5..20 ms (TM-1)"
#endif
#if SB_SAFETY_SENSORS_MAX < 6u || SB_SAFETY_SENSORS_MAX > 32u
#error "SB_SAFETY_SENSORS_MAX must be within 6..32 (the defaults use 6, ids are bits 0..31)"
#endif
#if SB_HEALTH_LIST_MAX != 32u
#error "HE-2 fixes the list at 32 entries"
#endif
#if SB_HEALTH_CONDS_MAX < SB_HEALTH_LIST_MAX || SB_HEALTH_CONDS_MAX > 255u
#error "SB_HEALTH_CONDS_MAX must be within 32..255"
#endif

#endif
