/* SPDX-License-Identifier: MIT */
#include "slambase/motion.h"

#include <string.h>

SB_STATIC_ASSERT(MOTION_FAULT_RIGHT == MOTION_FAULT_LEFT << 1u, "fault bit of wheel i: LEFT << i");

void motion_init(motion_t *m, const kin_limits_t *lim, int32_t half_track_mm_q16,
                 uint32_t cmd_timeout_ms, uint32_t liveness_timeout_ms, uint32_t tick_ms)
{
    memset(m, 0, sizeof(*m));
    /* lim and tick_ms are fixed from here on: the KI-4 limits (normal and
     * halved) and the per-tick steps once. */
    kin_body_limits(lim->v_max_mm_s, lim->w_max_mrad_s, &m->body_lim[0]);
    kin_body_limits(SB_MAX(lim->v_max_mm_s / 2, 1), SB_MAX(lim->w_max_mrad_s / 2, 1),
                    &m->body_lim[1]);
    m->wheel_max_mm_s = lim->wheel_max_mm_s;
    m->drive_enable = true;
    m->half_track_mm_q16 = half_track_mm_q16;
    m->cmd_timeout_ms = cmd_timeout_ms;
    m->liveness_timeout_ms = liveness_timeout_ms;
    m->tick_ms = tick_ms;
    kin_ramp_steps(lim, tick_ms, &m->steps);
    m->quick_step_mm_s_q16 = kin_step_mm_s_q16(lim->quick_decel_mm_s2, tick_ms);
    /* MS-3: no command until the first motion command arrives. */
}

void motion_set_derate(motion_t *m, bool half)
{
    m->derate = half;
}

static void set_target(motion_t *m, int32_t v_mm_s_q16, int32_t w_rad_s_q16, uint32_t now_ms)
{
    const kin_body_lim_t *bl = &m->body_lim[m->derate ? 1 : 0];
    m->v_target_mm_s_q16 = kin_clamp_abs(v_mm_s_q16, bl->v_q16);
    m->w_target_rad_s_q16 = kin_clamp_abs(w_rad_s_q16, bl->w_q16);
    m->have_cmd = true;
    m->ever_cmd = true;
    m->last_cmd_ms = now_ms; /* MS-2: fed only here */
}

void motion_cmd_velocity(motion_t *m, int32_t vx_m_s_q16, int32_t vy_m_s_q16,
                         int32_t w_rad_s_q16, uint32_t now_ms)
{
    if (vy_m_s_q16 != 0 && m->vy_ignored != UINT32_MAX) {
        m->vy_ignored++;
    }
    set_target(m, kin_vx_m_s_q16_to_mm_s_q16(vx_m_s_q16), w_rad_s_q16, now_ms);
}

/* mm/s -> mm/s Q16, saturated: mm_s * 65536 fits s32 iff mm_s is in
 * [-32768, 32767]. */
static int32_t mm_s_to_q16(int32_t mm_s)
{
    if (mm_s > 32767) {
        return INT32_MAX;
    }
    if (mm_s < -32768) {
        return INT32_MIN;
    }
    return mm_s * 65536;
}

void motion_cmd_wheels(motion_t *m, int32_t left_mm_s, int32_t right_mm_s, uint32_t now_ms)
{
    int32_t wheels[2] = {mm_s_to_q16(left_mm_s), mm_s_to_q16(right_mm_s)};
    int32_t v = 0;
    int32_t w = 0;
    kin_forward(wheels, m->half_track_mm_q16, &v, &w);
    set_target(m, v, w, now_ms);
}

void motion_link_frame(motion_t *m, uint32_t now_ms)
{
    m->link_armed = true;
    m->last_frame_ms = now_ms;
}

void motion_stop_event(motion_t *m, bool enter_fw_update, uint32_t now_ms)
{
    m->have_cmd = false;
    if (enter_fw_update) {
        m->fw_update = true;
        m->fw_update_ms = now_ms;
    }
}

void motion_fw_update_end(motion_t *m)
{
    m->fw_update = false;
}

bool motion_fw_update_active(const motion_t *m)
{
    return m->fw_update;
}

bool motion_tick(motion_t *m, uint8_t restrict_mask, uint32_t now_ms, int32_t wheel_mm_s_q16[2])
{
    bool link_lost = false;
    if (m->fw_update && sb_elapsed(now_ms, m->fw_update_ms, MOTION_FW_UPDATE_MAX_MS)) {
        m->fw_update = false;
    }
    /* MS-2: motion-command watchdog, RAMP stop on expiry. */
    if (m->have_cmd && sb_elapsed(now_ms, m->last_cmd_ms, m->cmd_timeout_ms)) {
        if ((m->v_target_mm_s_q16 != 0 || m->w_target_rad_s_q16 != 0) &&
            m->wd_expiries != UINT32_MAX) {
            m->wd_expiries++;
        }
        m->have_cmd = false;
    }
    /* MS-4: link liveness, RAMP stop and disarm until the next valid frame. */
    if (m->link_armed && sb_elapsed(now_ms, m->last_frame_ms, m->liveness_timeout_ms)) {
        m->link_armed = false;
        m->have_cmd = false;
        link_lost = true;
        if (m->link_expiries != UINT32_MAX) {
            m->link_expiries++;
        }
    }
    bool disable = (restrict_mask & MOTION_DISABLE) != 0u;
    bool any_fault = (restrict_mask & (MOTION_FAULT_LEFT | MOTION_FAULT_RIGHT)) != 0u;
    if (disable || any_fault) {
        m->have_cmd = false; /* released only by a new motion command */
    }
    int32_t v_t = m->have_cmd ? m->v_target_mm_s_q16 : 0;
    int32_t w_t = m->have_cmd ? m->w_target_rad_s_q16 : 0;

    int32_t wheels[2] = {0, 0};
    int32_t v_prev = m->v_mm_s_q16;
    int32_t w_prev = m->w_rad_s_q16;
    bool clamped = false;
    if (disable) {
        m->v_mm_s_q16 = 0;
        m->w_rad_s_q16 = 0;
    } else {
        kin_ramp_apply(&m->steps, &m->v_mm_s_q16, &m->w_rad_s_q16, v_t, w_t);
        if (m->wheels_of_vw && m->v_mm_s_q16 == v_prev && m->w_rad_s_q16 == w_prev) {
            /* steady: the same set-points as the last tick */
            wheels[0] = m->wheel_mm_s_q16[0];
            wheels[1] = m->wheel_mm_s_q16[1];
        } else {
            kin_inverse(m->v_mm_s_q16, m->w_rad_s_q16, m->half_track_mm_q16, wheels);
            kin_clamp_wheels(m->wheel_max_mm_s, wheels);
        }
        int32_t quick = m->quick_step_mm_s_q16;
        bool quick_all = (restrict_mask & MOTION_QUICK) != 0u || any_fault;
        /* No restriction: every wheel keeps its set-point. */
        for (unsigned i = 0; restrict_mask != 0u && i < 2u; i++) {
            int32_t want = wheels[i];
            if (quick_all) {
                want = 0;
            }
            if ((restrict_mask & MOTION_INHIBIT_FORWARD) != 0u && want > 0) {
                want = 0;
            }
            if ((restrict_mask & MOTION_INHIBIT_BACKWARD) != 0u && want < 0) {
                want = 0;
            }
            if ((restrict_mask & (MOTION_FAULT_LEFT << i)) != 0u) {
                wheels[i] = 0; /* that drive is disabled */
                clamped = true;
            } else if (want != wheels[i]) {
                /* QUICK stop of the blocked component, from the wheel's
                 * last set-point, bypassing the ramps. */
                wheels[i] = kin_approach(m->wheel_mm_s_q16[i], want, quick);
                clamped = true;
            }
        }
        if (clamped) {
            kin_forward(wheels, m->half_track_mm_q16, &m->v_mm_s_q16, &m->w_rad_s_q16);
        }
    }
    m->wheels_of_vw = !disable && !clamped;
    m->drive_enable = !disable;
    m->restrict_mask = restrict_mask;
    m->wheel_mm_s_q16[0] = wheels[0];
    m->wheel_mm_s_q16[1] = wheels[1];
    wheel_mm_s_q16[0] = wheels[0];
    wheel_mm_s_q16[1] = wheels[1];
    return link_lost;
}
