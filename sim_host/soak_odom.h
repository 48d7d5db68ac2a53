/* SPDX-License-Identifier: MIT */
/* Soak: the client's odometry against the plant's ground truth, window by
 * window, with a bound from the encoder quantum and the plant's physical
 * limits that does not grow with the length of the run (soak_odom.c has the
 * derivation). Host code. */
#ifndef SIM_SOAK_ODOM_H
#define SIM_SOAK_ODOM_H

#include <stdbool.h>
#include <stdint.h>

typedef struct {
    double x_mm, y_mm, th_rad;
} sodom_pose_t;

typedef struct {
    /* ---- physical and configured constants ---- */
    double q_m;          /* true travel per encoder count (1 / counts_per_m) */
    double fw_m_per_count; /* the firmware's configured scale (CF-5 default) */
    double track_m;      /* true track */
    double window_ms;    /* minimum window length */
    double tick_s;       /* control tick (TM-1) */
    /* ---- the open window ---- */
    bool anchored;
    sodom_pose_t a_cl, a_tr;  /* client and truth at the anchor */
    uint32_t a_ms;
    double path_m;      /* sum |ds| of the truth since the anchor */
    double turn_rad;    /* sum |dtheta| */
    double within_tick_m; /* sum over 10 ms blocks of the within-tick term */
    unsigned answers;
    /* within-tick accumulation (blocks of one tick) */
    unsigned blk_ms;
    double blk_w, blk_a, blk_v, blk_alpha; /* maxima over the previous and this block */
    double cur_w, cur_a, cur_v, cur_alpha; /* maxima over this block */
    double prev_w, prev_v[2];
    bool have_prev;
    /* ---- results ---- */
    unsigned long windows;
    unsigned long broken;   /* windows abandoned after their first answer (a lost answer, a lifted wheel) */
    unsigned long failed;
    double worst_ratio;     /* max error / bound over the windows */
    double worst_err_mm, worst_bound_mm;
    double worst_th_err_rad, worst_th_bound_rad;
    double max_err_mm;      /* largest position error of any window */
    double sum_path_m;      /* path covered by the checked windows */
    uint32_t first_fail_ms;
} soak_odom_t;

/* q_m: the plant's metres per count; fw_m_per_count: the firmware's
 * configured scale; track_m: the plant's true track. */
void sodom_init(soak_odom_t *o, double q_m, double fw_m_per_count, double track_m);

/* Every simulated ms, with the plant after its step: body speed (m/s), yaw
 * rate (rad/s), wheel surface speeds (m/s), |ds| and |dtheta| of the step. */
void sodom_truth_ms(soak_odom_t *o, double v_m_s, double w_rad_s, const double wheel_m_s[2],
                    double ds_m, double dth_rad);

/* The window in progress cannot be checked (an answer was lost or came
 * through a fault, a wheel is lifted...). The next answer anchors anew. */
void sodom_break(soak_odom_t *o);

/* A clean dead-reckoning answer: the client's composed pose after it and
 * the truth at the tick it reports (ts_ms). Closes and checks the window
 * when it is long enough, then anchors the next one. */
void sodom_answer(soak_odom_t *o, uint32_t ts_ms, const sodom_pose_t *client,
                  const sodom_pose_t *truth);

#endif
