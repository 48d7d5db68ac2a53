/* SPDX-License-Identifier: MIT */
/* Motion command path and safety chain (behaviour.md §2, §3): command
 * target, motion-command watchdog (MS-2), link liveness (MS-4), stop events
 * (MS-5, MS-6), power-up hold (MS-3), limits and ramps (KI-4..KI-7), and the
 * per-direction clamp of safety inhibits (SI-5). Pure logic: time given. */
#ifndef SLAMBASE_MOTION_H
#define SLAMBASE_MOTION_H

#include "proto/sb_defs.h"
#include "slambase/kin.h"

#define MOTION_FW_UPDATE_MAX_MS (15u * 60u * 1000u) /* MS-6 */

/* Per-tick restrictions from the rest of the firmware (sensors, drives). */
#define MOTION_INHIBIT_FORWARD 0x01u  /* wheels clamped to <= 0 */
#define MOTION_INHIBIT_BACKWARD 0x02u /* wheels clamped to >= 0 */
#define MOTION_DISABLE 0x04u          /* torque off, target 0 (MS-1 rows 2, 3) */
#define MOTION_QUICK 0x08u            /* QUICK stop of both wheels (MS-1 row 5) */
#define MOTION_FAULT_LEFT 0x10u       /* left drive offline/faulted (MS-1 row 4) */
#define MOTION_FAULT_RIGHT 0x20u      /* right drive offline/faulted */

typedef struct {
    kin_body_lim_t body_lim[2]; /* KI-4 limits, [1] halved (derate) */
    int32_t wheel_max_mm_s;      /* KI-5 */
    int32_t half_track_mm_q16;
    uint32_t cmd_timeout_ms;
    uint32_t liveness_timeout_ms;
    uint32_t tick_ms;
    kin_ramp_steps_t steps;      /* ramp steps of one tick, from lim and tick_ms */
    int32_t quick_step_mm_s_q16; /* QUICK stop step of one tick */

    bool have_cmd;          /* a motion command is in force */
    bool ever_cmd;          /* a motion command was ever accepted */
    int32_t v_target_mm_s_q16;
    int32_t w_target_rad_s_q16;
    uint32_t last_cmd_ms;

    bool link_armed;        /* MS-4 */
    uint32_t last_frame_ms;

    bool fw_update;         /* MS-6 */
    uint32_t fw_update_ms;

    int32_t v_mm_s_q16;     /* applied, after ramps and clamps */
    int32_t w_rad_s_q16;
    int32_t wheel_mm_s_q16[2];
    bool wheels_of_vw;      /* wheel_mm_s_q16 is kin_inverse + kin_clamp_wheels of (v, w) */
    uint8_t restrict_mask;  /* last tick's MOTION_* mask */
    bool drive_enable;      /* torque on (false under DISABLE) */
    bool derate;            /* KI-4 halved limits */

    uint32_t wd_expiries;   /* MS-2: expiries with a non-zero target */
    uint32_t link_expiries;
    uint32_t vy_ignored;    /* KI-3 */
} motion_t;

void motion_init(motion_t *m, const kin_limits_t *lim, int32_t half_track_mm_q16,
                 uint32_t cmd_timeout_ms, uint32_t liveness_timeout_ms, uint32_t tick_ms);

/* SET_V_AND_GET_DEADRECKON (KI-2, KI-3, KI-4): stores the limited target and
 * feeds the watchdog. */
void motion_cmd_velocity(motion_t *m, int32_t vx_m_s_q16, int32_t vy_m_s_q16,
                         int32_t w_rad_s_q16, uint32_t now_ms);

/* SET_BASE_MOTOR (KI-6): wheel speeds in mm/s through the same pipeline. */
void motion_cmd_wheels(motion_t *m, int32_t left_mm_s, int32_t right_mm_s, uint32_t now_ms);

/* Every valid frame (MS-4): refreshes and arms link liveness. */
void motion_link_frame(motion_t *m, uint32_t now_ms);

/* CORE_DISCONNECT (MS-5) and FIRMWARE_UPDATE (MS-6): discard the command,
 * RAMP to zero; enter_fw_update enters firmware-update mode. */
void motion_stop_event(motion_t *m, bool enter_fw_update, uint32_t now_ms);

/* FIRMWARE_UPDATE_OK / SYSTEM_UP_OK: leave firmware-update mode. */
void motion_fw_update_end(motion_t *m);

/* One control tick. restrict_mask: MOTION_* restrictions in force this tick
 * (MS-1: every applicable row takes effect; none relaxes another):
 *  - DISABLE: wheels 0 at once, torque off, command discarded;
 *  - FAULT_LEFT/RIGHT: that wheel 0 at once, the other QUICK to 0, command
 *    discarded (a new motion command is needed once the fault clears);
 *  - QUICK: both wheels QUICK to 0 (wheel drop);
 *  - INHIBIT_FORWARD/BACKWARD: wheel set-points clamped to <= 0 / >= 0; a
 *    wheel moving in the blocked direction stops at quick_decel (QUICK);
 *    the ramp state follows the clamped wheels (SI-5, SI-8). 
 * Writes the wheel set-points (mm/s Q16, [0] left). Returns true when link
 * liveness expired in this tick (the caller raises CORE_LINK_LOST unless
 * motion_fw_update_active). Cost: O(1). */
bool motion_tick(motion_t *m, uint8_t restrict_mask, uint32_t now_ms, int32_t wheel_mm_s_q16[2]);

bool motion_fw_update_active(const motion_t *m);

/* KI-4: while TEMPERATURE_HIGH is at ERROR level the body limits are
 * halved. Takes effect from the next command. */
void motion_set_derate(motion_t *m, bool half);


#endif
