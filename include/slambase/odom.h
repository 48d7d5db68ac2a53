/* SPDX-License-Identifier: MIT */
/* Wheel odometry of a differential-drive base (behaviour.md §4, OD-1 ... OD-10;
 * protocol.md §9.5, §9.10). See docs/odometry.md for the numerics.
 *
 * Contract:
 *  - The caller owns the odom_t (no heap) and calls every function from the
 *    cooperative loop only: odom_tick from the control task once per control
 *    tick, the others between ticks (OD-6: a tick is never split).
 *  - Time and inputs are parameters (style.md §4); no clock, no HAL.
 *  - Integer only: poses X, Y are s64 mm Q32, heading a u32 binary angle
 *    (2^32 = one turn, CCW positive), sin/cos from a 17-node Q30
 *    quarter-wave table with a Taylor step at the nearest node
 *    (|err| <= 2e-9, i.e. 150 x inside OD-5's 3e-7).
 *  - Cost bound: every function is O(1), no loops over data. odom_tick's
 *    common path has no 64-bit division: 32-bit divisions (M4 UDIV) of
 *    values proven to fit, a carried mm remainder, 32 x 32 -> 64 multiplies
 *    and one sin/cos evaluation; exact 64-bit fallbacks (the 64 / 32-bit
 *    divisions of slambase/sb_div.h, no libgcc __aeabi_*divmod) only for
 *    out-of-range inputs (measured cost: docs/odometry.md "Cost").
 *  - Pointers must be non-NULL and wheel indices 0 (left) or 1 (right):
 *    violations are programming errors (SB_ASSERT). Encoder data is untrusted
 *    input: implausible deltas are rejected and counted (OD-2), never asserted.
 *  - Direction (geom.invert_l/r) is applied at the HAL boundary (KI-8), so
 *    counts here are already "positive = forward". */
#ifndef SLAMBASE_ODOM_H
#define SLAMBASE_ODOM_H

#include <stdbool.h>
#include <stdint.h>

#define ODOM_STATUS_STALL 0x02U          /* OD-10 */
#define ODOM_STATUS_TRACTION_LOST 0x04U  /* OD-10 */

/* Default scale: 156.4945 um per count (6390 counts/m), in Q16. */
#define ODOM_DEFAULT_UM_PER_COUNT_Q16 10256024U

/* Measured speed window (KI-8): position difference over up to this many
 * ticks (at least 2 must be available, else the speed reads 0). A power of
 * two (the history ring's index wraps with a mask). */
#define ODOM_SPEED_WINDOW_TICKS 4U

/* Configuration, copied by odom_init/odom_set_cfg. Ranges (SB_ASSERT):
 * um_per_count_q16 in [1 um, 10000 um] Q16, half_track_mm_q16 in
 * [25 mm, 1000 mm] Q16, wheel_max_mm_s in [1, 5000], tick_ms in [1, 100],
 * counter_bits in [16, 32]. */
typedef struct {
    uint32_t um_per_count_q16[2]; /* OD-3, per wheel, [0]=left [1]=right; default 156.4945 um -> 10256024 */
    int32_t half_track_mm_q16;    /* R = geom.track_mm/2, default 118 mm */
    int32_t wheel_max_mm_s;       /* OD-2 plausibility: reject |delta| > 2*wheel_max*dt + 2 counts */
    uint32_t tick_ms;             /* control period, 10 */
    uint8_t counter_bits;         /* encoder counter width, 16..32; deltas are modular in that width */
} odom_cfg_t;

/* Inputs of one control tick, as read once by the composition root. */
typedef struct {
    uint32_t count[2];            /* raw encoder/position counts this tick (low counter_bits used) */
    uint32_t now_ms;              /* time of this tick */
    int32_t cmd_mm_s[2];          /* commanded wheel speed, for OD-2 (c) and OD-10 STALL */
    bool drive_current[2];        /* drive reports current flowing */
    bool drive_encoder_fault[2];  /* drive reports an encoder fault */
    bool drive_stall[2];          /* drive reports stall / over-current */
    bool wheel_drop;              /* debounced wheel drop (OD-10 TRACTION_LOST) */
} odom_tick_in_t;

/* One reported increment (protocol.md §9.10). */
typedef struct {
    int32_t dx_mm_q16, dy_mm_q16, dtheta_deg_q16; /* OD-6: rounded, saturated, dtheta in (-180,+180] deg Q16 */
    uint32_t timestamp_ms;                          /* OD-7: time of last tick included */
} odom_delta_t;

/* Per-wheel state. Private: read only through the functions below. */
typedef struct {
    uint32_t prev_count;       /* last raw count (masked) */
    uint32_t k_um_q16;         /* cfg.um_per_count_q16 of this wheel */
    uint32_t plaus_fast_counts; /* OD-2: |delta| <= this is plausible for any dt >= tick_ms */
    uint32_t rem_b;            /* total_um_q16 - 1000 * round(total_um_q16 / 1000), in [-500, 500],
                                  + 500 + 2e9: the remainder of the mm Q16 travel already integrated */
    int64_t total_um_q16;      /* OD-9 cumulative signed travel, um Q16 */
    int64_t hist_um_q16[ODOM_SPEED_WINDOW_TICKS]; /* KI-8 position history (ring) */
    int32_t speed_mm_s_q16;    /* KI-8 measured speed */
    uint32_t rejected_total;   /* OD-2 rejected deltas since power-up */
    uint8_t flags;             /* fault / timer state bits (odom.c WF_*); 0 = all normal */
    uint8_t rej_n;             /* number of rejections so far, counted up to 3 */
    uint32_t rej_ms[2];        /* times of the last two rejections, newest first */
    uint32_t fault_event_ms;   /* OD-2: last time a fault condition held */
    uint32_t stuck_since_ms;   /* OD-2 (c) timer start */
    uint32_t stall_cond_since_ms; /* OD-10 "measured < 10 % of command" timer start */
    uint32_t track_since_ms;   /* OD-10 normal tracking while stalled, timer start */
} odom_wheel_t;

/* Odometry instance. Private fields; the caller only allocates it. */
typedef struct {
    odom_cfg_t cfg;
    uint32_t bam_per_mm_q24;   /* heading per (dR - dL) mm Q16 LSB, binary angle Q24 (< 2^32 for R >= 25 mm) */
    uint32_t count_mask;
    int64_t x_mm_q32;          /* OD-4/OD-5 open increment */
    int64_t y_mm_q32;
    uint32_t theta_bam;
    int32_t theta_sub45;       /* heading residual below 1 bam, 1/45 bam units, [0, 45) */
    uint32_t theta_carry_q24;  /* sub-binary-angle remainder of the heading, [0, 2^24) */
    uint32_t last_tick_ms;     /* OD-7 */
    uint32_t hist_ms[ODOM_SPEED_WINDOW_TICKS]; /* KI-8 sample times (ring, power-up time at first) */
    uint8_t hist_head;         /* slot of the oldest history sample, the next one replaced */
    bool no_speed;             /* before the first tick: no speed on it (KI-8: >= 2 ticks) */
    bool wheel_drop;
    odom_wheel_t w[2];
} odom_t;

/* Power-up (OD-8): zero the increment, the cumulative distances and all
 * fault state; count_l/count_r are the current raw counts, now_ms the time.
 * cfg is copied; the pointer is not kept. */
void odom_init(odom_t *o, const odom_cfg_t *cfg, uint32_t count_l, uint32_t count_r,
               uint32_t now_ms);

/* Replace the configuration at run time (settings change) without losing the
 * open increment, the totals or the last counts. cfg is copied. */
void odom_set_cfg(odom_t *o, const odom_cfg_t *cfg);

/* Once per control tick (OD-1 ... OD-4, OD-9, OD-10, KI-8). in is read only
 * during the call. Rejected deltas (OD-2) count as zero travel. */
void odom_tick(odom_t *o, const odom_tick_in_t *in);

/* OD-6/OD-7: close the open increment at the last completed tick, report it
 * in *out (rounded to nearest, dx/dy saturated, dtheta in (-180, +180]) and
 * start a new one. The sub-LSB rounding residual is carried into the new
 * increment (re-expressed in the reported frame) so repeated polling does not
 * accumulate rounding; a saturated excess is discarded. */
void odom_take_increment(odom_t *o, odom_delta_t *out);

/* OD-8 new Core session: zero the open increment (and its carried residual).
 * Totals, faults and status are untouched. */
void odom_discard_increment(odom_t *o);

/* OD-9: floor(total_um / 1000) mm truncated to s32 (wrapping modulo 2^32). */
int32_t odom_cum_mm(const odom_t *o, unsigned wheel);

/* OD-10 status byte: ODOM_STATUS_STALL | ODOM_STATUS_TRACTION_LOST. */
uint8_t odom_motor_status(const odom_t *o);

/* OD-2 ODOMETRY_DOWN condition of one wheel. Raised when >= 3 deltas were
 * rejected within 1 s, the drive reports an encoder fault, or the wheel is
 * commanded at >= 50 mm/s with zero counts for >= 1 s while the drive
 * reports current. Cleared by the first tick >= 5 s after the last such
 * event. The health module maps it to MOTION / ODOMETRY_DOWN. */
bool odom_encoder_fault(const odom_t *o, unsigned wheel);

/* OD-2 rejected deltas of one wheel since power-up (wraps). */
uint32_t odom_rejected_total(const odom_t *o, unsigned wheel);

/* KI-8 measured wheel speed, mm/s Q16, from the position difference over the
 * last min(ticks seen, ODOM_SPEED_WINDOW_TICKS) ticks (0 below 2 ticks). */
int32_t odom_wheel_speed_mm_s_q16(const odom_t *o, unsigned wheel);

/* Numeric helpers, exposed for tests and other modules. */
/* sin/cos of a binary angle (2^32 = one turn), Q30, |err| <= 2e-9 (1.26e-9
 * measured); exact at multiples of a quarter turn. */
int32_t odom_sin_q30(uint32_t theta_bam);
int32_t odom_cos_q30(uint32_t theta_bam);
/* OD-5/OD-6: binary angle -> degrees Q16, round(theta * 45 / 8192) with ties
 * away from zero, mapped to (-180, +180]: 0x80000000 -> +0x00B40000. */
int32_t odom_bam_to_deg_q16(uint32_t theta_bam);

#endif
