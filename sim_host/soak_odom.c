/* SPDX-License-Identifier: MIT */
/* Soak odometry check: see soak_odom.h.
 *
 * Why windows. Over 24 h the client's composed pose drifts from the truth
 * for reasons the firmware cannot know or help: an answer lost to a link
 * fault takes its increment with it (the protocol has no retransmission),
 * a lifted wheel spins while the body stands, and a heading error of one
 * encoder count acts over the whole path. A bound on the total error must
 * therefore grow with the path. Instead the soak checks the motion between
 * two clean answers at least window_ms apart, with nothing lost in between,
 * in the frame of the first one: the client's relative pose against the
 * truth's relative pose over the same ticks. Its bound depends only on what
 * happened inside the window, so it stays the same however long the run.
 *
 * The bound. q = true travel per count (1/6390 m), b = true track.
 * 1. Counts are floor(travel / q) (plant.c), so each wheel's count change
 *    over any interval differs from its true travel change by less than q,
 *    the difference of the two wheels by less than 2q: the heading change
 *    from counts, (dR - dL) / b, is within 2q / b of the truth's at every
 *    tick of the window. The firmware carries its sub-LSB remainders
 *    (OD-6), so the client's sum of reported dtheta is within half an LSB
 *    (0.5 / 65536 deg) of the firmware's heading at each end. Its
 *    configured scale (156.4945 um, CF-5) differs from q by a relative
 *    |s / q - 1|, and its Q16 / Q24 representations of s and 1/R add less
 *    than 1e-6: that much of the window's total turn on top.
 *       th_bound = 2q/b + 2 * 0.5 LSB + scale_err * turn
 * 2. Position: both paths are sums of heading-rotated travel. Their
 *    difference splits into (travel) x (heading error) <= path * th_bound,
 *    and (heading) x (travel error): summed by parts, the cumulative
 *    travel error (< q for the mean of the two wheels, plus scale_err *
 *    path) times (1 + the total turn in the window).
 * 3. Within one 10 ms tick the firmware assumes constant curvature (the
 *    half-angle chord, OD-4); the plant's path bends with its accelerations.
 *    For a tick of length T with speed v, yaw rate w, wheel acceleration a
 *    and yaw acceleration alpha (their maxima over the tick), the lateral
 *    difference of int v sin(phi - phi_mid) is at most
 *       w a T^3 / 4 + v alpha T^3 / 2 + v T (w T)^3 / 48
 *    (speed varying against a linear heading; heading deviating from linear
 *    by at most alpha T^2 / 2; the cubic term of the sine). The maxima come
 *    from the plant, per 10 ms block; a tick lies within two consecutive
 *    blocks, so the term of each block is taken over it and its successor.
 * 4. The sine/cosine table (<= 3e-7, OD-5) over the path, and the Q16
 *    rounding of dx and dy (carried, <= 8 nm per answer) per answer.
 * The plant's 1 ms half-angle integration is exact for its polyline; the
 * truth is sampled at the same tick the answer reports (soak.c). */
#include "soak_odom.h"

#include <math.h>
#include <string.h>

#define DEG_RAD (M_PI / 180.0)
#define HALF_LSB_RAD (0.5 / 65536.0 * DEG_RAD)
#define TABLE_ERR 3e-7
#define REPR_ERR 1e-6

void sodom_init(soak_odom_t *o, double q_m, double fw_m_per_count, double track_m)
{
    memset(o, 0, sizeof(*o));
    o->q_m = q_m;
    o->fw_m_per_count = fw_m_per_count;
    o->track_m = track_m;
    o->window_ms = 10000.0;
    o->tick_s = 0.010;
}

static double within_tick_m(double w, double a, double v, double alpha, double t)
{
    double t3 = t * t * t;
    double wt = w * t;
    return w * a * t3 / 4.0 + v * alpha * t3 / 2.0 + v * t * wt * wt * wt / 48.0;
}

void sodom_truth_ms(soak_odom_t *o, double v_m_s, double w_rad_s, const double wheel_m_s[2],
                    double ds_m, double dth_rad)
{
    double a = 0.0;
    double alpha = 0.0;
    if (o->have_prev) {
        for (int i = 0; i < 2; i++) {
            double ai = fabs(wheel_m_s[i] - o->prev_v[i]) / 0.001;
            a = ai > a ? ai : a;
        }
        alpha = fabs(w_rad_s - o->prev_w) / 0.001;
    }
    o->prev_v[0] = wheel_m_s[0];
    o->prev_v[1] = wheel_m_s[1];
    o->prev_w = w_rad_s;
    o->have_prev = true;
    if (!o->anchored) {
        return;
    }
    o->path_m += fabs(ds_m);
    o->turn_rad += fabs(dth_rad);
    /* block maxima; blk_* keep the union of the previous and this block */
    double w = fabs(w_rad_s);
    double v = fabs(v_m_s);
    o->blk_w = w > o->blk_w ? w : o->blk_w;
    o->blk_a = a > o->blk_a ? a : o->blk_a;
    o->blk_v = v > o->blk_v ? v : o->blk_v;
    o->blk_alpha = alpha > o->blk_alpha ? alpha : o->blk_alpha;
    if (o->blk_ms == 0u) {
        o->cur_w = o->cur_a = o->cur_v = o->cur_alpha = 0.0;
    }
    o->cur_w = w > o->cur_w ? w : o->cur_w;
    o->cur_a = a > o->cur_a ? a : o->cur_a;
    o->cur_v = v > o->cur_v ? v : o->cur_v;
    o->cur_alpha = alpha > o->cur_alpha ? alpha : o->cur_alpha;
    if (++o->blk_ms >= 10u) {
        /* blk_* hold max(previous block, this block) */
        o->within_tick_m += within_tick_m(o->blk_w, o->blk_a, o->blk_v, o->blk_alpha, o->tick_s);
        o->blk_w = o->cur_w;
        o->blk_a = o->cur_a;
        o->blk_v = o->cur_v;
        o->blk_alpha = o->cur_alpha;
        o->blk_ms = 0u;
    }
}

void sodom_break(soak_odom_t *o)
{
    if (o->anchored && o->answers > 0u) {
        o->broken++;
    }
    o->anchored = false;
}

static void anchor(soak_odom_t *o, uint32_t ts_ms, const sodom_pose_t *client,
                   const sodom_pose_t *truth)
{
    o->anchored = true;
    o->a_cl = *client;
    o->a_tr = *truth;
    o->a_ms = ts_ms;
    o->path_m = 0.0;
    o->turn_rad = 0.0;
    o->within_tick_m = 0.0;
    o->answers = 0;
    o->blk_ms = 0u;
    o->blk_w = o->blk_a = o->blk_v = o->blk_alpha = 0.0;
}

/* p - a rotated into a's frame (mm) */
static void relative(const sodom_pose_t *a, const sodom_pose_t *p, double *x, double *y)
{
    double dx = p->x_mm - a->x_mm;
    double dy = p->y_mm - a->y_mm;
    double c = cos(a->th_rad);
    double s = sin(a->th_rad);
    *x = dx * c + dy * s;
    *y = -dx * s + dy * c;
}

void sodom_answer(soak_odom_t *o, uint32_t ts_ms, const sodom_pose_t *client,
                  const sodom_pose_t *truth)
{
    if (!o->anchored) {
        anchor(o, ts_ms, client, truth);
        return;
    }
    o->answers++;
    if ((double)(uint32_t)(ts_ms - o->a_ms) < o->window_ms) {
        return;
    }
    double cx;
    double cy;
    double tx;
    double ty;
    relative(&o->a_cl, client, &cx, &cy);
    relative(&o->a_tr, truth, &tx, &ty);
    double err_mm = hypot(cx - tx, cy - ty);
    double th_err = fabs(remainder((client->th_rad - o->a_cl.th_rad) -
                                       (truth->th_rad - o->a_tr.th_rad),
                                   2.0 * M_PI));
    double scale_err = fabs(o->fw_m_per_count / o->q_m - 1.0) + REPR_ERR;
    double th_bound = 2.0 * o->q_m / o->track_m + 2.0 * HALF_LSB_RAD + scale_err * o->turn_rad;
    double bound_m = (o->q_m + scale_err * o->path_m) * (1.0 + o->turn_rad) +
                     o->path_m * (th_bound + TABLE_ERR) + 2.0 * o->within_tick_m +
                     (double)o->answers * 2.0 * 8e-9;
    double bound_mm = bound_m * 1000.0;
    o->windows++;
    o->sum_path_m += o->path_m;
    double ratio = err_mm / bound_mm;
    double th_ratio = th_err / th_bound;
    if (ratio > o->worst_ratio) {
        o->worst_ratio = ratio;
        o->worst_err_mm = err_mm;
        o->worst_bound_mm = bound_mm;
    }
    if (th_ratio > o->worst_th_err_rad / (o->worst_th_bound_rad > 0.0 ? o->worst_th_bound_rad : 1.0)) {
        o->worst_th_err_rad = th_err;
        o->worst_th_bound_rad = th_bound;
    }
    o->max_err_mm = err_mm > o->max_err_mm ? err_mm : o->max_err_mm;
    if (err_mm > bound_mm || th_err > th_bound) {
        if (o->failed == 0u) {
            o->first_fail_ms = ts_ms;
        }
        o->failed++;
    }
    anchor(o, ts_ms, client, truth);
}
