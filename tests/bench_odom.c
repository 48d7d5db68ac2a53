/* SPDX-License-Identifier: MIT */
/* Odometry benchmark (not a test): pose error of our fixed-point integration
 * against a double exact-arc model, side by side with the Slamtec reference
 * method (one full-angle projection per poll, float), for several scenarios
 * and poll rates at 100 Hz control. Counts are exact at 1 um per count
 * (OD-11 setup), so the numbers show the method, not encoder resolution.
 * Also counts the odom_tick / odom_take_increment calls for per-call cost
 * measurements under callgrind (see docs/odometry.md). */
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>

#include "proto/sb_defs.h"
#include "slambase/odom.h"

#define PI 3.14159265358979323846
#define R_MM 118.0
#define MAX_TICKS 40000

typedef struct {
    double x, y, th;
} pose_t;

static int64_t g_dl[MAX_TICKS];
static int64_t g_dr[MAX_TICKS];
static unsigned long g_ticks_called;
static unsigned long g_takes_called;

/* Append constant wheel speeds (mm/s) for duration_s; counts are the exact
 * continuous positions rounded to 1 um at each 10 ms tick. */
static unsigned add_segment(unsigned n, double vl, double vr, double duration_s)
{
    double t0_l = 0.0;
    double t0_r = 0.0;
    unsigned ticks = (unsigned)ceil(duration_s * 100.0 - 1e-9);
    int64_t base_l = 0;
    int64_t base_r = 0;
    for (unsigned i = 0; i < n; i++) {
        base_l += g_dl[i];
        base_r += g_dr[i];
    }
    int64_t cl = base_l;
    int64_t cr = base_r;
    for (unsigned k = 1; k <= ticks && n < MAX_TICKS; k++) {
        double t = fmin(k * 0.01, duration_s);
        int64_t nl = base_l + llround(t0_l + vl * t * 1000.0);
        int64_t nr = base_r + llround(t0_r + vr * t * 1000.0);
        g_dl[n] = nl - cl;
        g_dr[n] = nr - cr;
        cl = nl;
        cr = nr;
        n++;
    }
    return n;
}

static uint64_t rng_next(uint64_t *st)
{
    *st ^= *st >> 12;
    *st ^= *st << 25;
    *st ^= *st >> 27;
    return *st * 2685821657736338717ULL;
}

static double rng_uniform(uint64_t *st, double lo, double hi)
{
    return lo + (hi - lo) * (double)(rng_next(st) >> 11) / 9007199254740992.0;
}

static unsigned random_drive(uint64_t seed, double path_mm)
{
    uint64_t st = seed;
    double vl = 0.0, vr = 0.0, tl = 0.0, tr = 0.0, pl = 0.0, pr = 0.0, path = 0.0;
    int64_t cl = 0, cr = 0;
    unsigned n = 0;
    while (path < path_mm && n < MAX_TICKS) {
        if (n % 50U == 0U) {
            tl = rng_uniform(&st, -600.0, 600.0);
            tr = rng_uniform(&st, -600.0, 600.0);
        }
        vl += fmax(-15.0, fmin(15.0, tl - vl));
        vr += fmax(-15.0, fmin(15.0, tr - vr));
        pl += vl * 10.0;
        pr += vr * 10.0;
        int64_t nl = llround(pl);
        int64_t nr = llround(pr);
        g_dl[n] = nl - cl;
        g_dr[n] = nr - cr;
        cl = nl;
        cr = nr;
        path += fabs(vl + vr) / 2.0 * 0.01;
        n++;
    }
    return n;
}

static void compose(pose_t *p, double dx, double dy, double dth)
{
    double c = cos(p->th);
    double s = sin(p->th);
    p->x += dx * c - dy * s;
    p->y += dx * s + dy * c;
    p->th += dth;
}

static pose_t exact_model(unsigned n)
{
    pose_t p = {0.0, 0.0, 0.0};
    for (unsigned i = 0; i < n; i++) {
        double dl = (double)g_dl[i] / 1000.0;
        double dr = (double)g_dr[i] / 1000.0;
        double ds = (dl + dr) / 2.0;
        double dth = (dr - dl) / (2.0 * R_MM);
        double chord = fabs(dth) < 1e-12 ? ds : 2.0 * ds / dth * sin(dth / 2.0);
        p.x += chord * cos(p.th + dth / 2.0);
        p.y += chord * sin(p.th + dth / 2.0);
        p.th += dth;
    }
    return p;
}

static pose_t ours(unsigned n, unsigned poll_every)
{
    odom_cfg_t cfg = {{65536U, 65536U}, (int32_t)(R_MM * 65536.0), 800, 10U, 32U};
    odom_t o;
    odom_init(&o, &cfg, 0U, 0U, 0U);
    odom_tick_in_t in = {0};
    pose_t p = {0.0, 0.0, 0.0};
    for (unsigned i = 0; i < n; i++) {
        in.count[0] += (uint32_t)g_dl[i];
        in.count[1] += (uint32_t)g_dr[i];
        in.now_ms += 10U;
        odom_tick(&o, &in);
        g_ticks_called++;
        if ((i + 1U) % poll_every == 0U || i + 1U == n) {
            odom_delta_t d;
            odom_take_increment(&o, &d);
            g_takes_called++;
            compose(&p, d.dx_mm_q16 / 65536.0, d.dy_mm_q16 / 65536.0,
                    d.dtheta_deg_q16 / 65536.0 * PI / 180.0);
        }
    }
    return p;
}

/* Slamtec reference method: sum the wheel travel over the poll interval,
 * then one full-angle projection dx = d cos(dth), dy = d sin(dth), in float. */
static pose_t reference(unsigned n, unsigned poll_every)
{
    pose_t p = {0.0, 0.0, 0.0};
    float sl = 0.0f;
    float sr = 0.0f;
    for (unsigned i = 0; i < n; i++) {
        sl += (float)g_dl[i] / 1000.0f;
        sr += (float)g_dr[i] / 1000.0f;
        if ((i + 1U) % poll_every == 0U || i + 1U == n) {
            float d = (sl + sr) / 2.0f;
            float dth = (sr - sl) / (2.0f * (float)R_MM);
            float dx = d * cosf(dth);
            float dy = d * sinf(dth);
            compose(&p, (double)dx, (double)dy, (double)dth);
            sl = 0.0f;
            sr = 0.0f;
        }
    }
    return p;
}

static double ang_err_deg(double a, double b)
{
    double d = fmod((a - b) * 180.0 / PI, 360.0);
    if (d > 180.0) {
        d -= 360.0;
    } else if (d < -180.0) {
        d += 360.0;
    }
    return fabs(d);
}

static int row(const char *name, unsigned n, unsigned poll_hz)
{
    unsigned every = 100U / poll_hz;
    pose_t m = exact_model(n);
    pose_t a = ours(n, every);
    pose_t r = reference(n, every);
    double ea = hypot(a.x - m.x, a.y - m.y);
    double ha = ang_err_deg(a.th, m.th);
    double er = hypot(r.x - m.x, r.y - m.y);
    double hr = ang_err_deg(r.th, m.th);
    int ok = ea <= 0.1 && ha <= 0.01;
    printf("| %-22s | %3u | %11.6f | %12.8f | %11.4f | %12.6f | %s |\n", name, poll_hz, ea, ha,
           er, hr, ok ? "yes" : "NO");
    return ok;
}

int main(void)
{
    static const unsigned rates[] = {10U, 20U, 50U};
    int all_ok = 1;
    printf("100 Hz control, 1 um/count, R = 118 mm; error vs exact-arc double model\n");
    printf("| %-22s | %3s | %11s | %12s | %11s | %12s | %s |\n", "scenario", "Hz", "ours mm",
           "ours deg", "ref mm", "ref deg", "<=0.1mm,0.01deg");
    printf("|------------------------|-----|-------------|--------------|-------------|"
           "--------------|-----|\n");
    for (unsigned k = 0; k < 3; k++) {
        unsigned n = add_segment(0, 141.0, 259.0, PI);
        all_ok &= row("quarter circle R0.4m", n, rates[k]);
    }
    for (unsigned k = 0; k < 3; k++) {
        unsigned n = add_segment(0, -118.0, 118.0, 2.0 * PI);
        all_ok &= row("spin in place 360", n, rates[k]);
    }
    for (unsigned k = 0; k < 3; k++) {
        unsigned n = add_segment(0, 200.0, 200.0, 5.0);
        n = add_segment(n, -200.0, -200.0, 5.0);
        all_ok &= row("1 m forward and back", n, rates[k]);
    }
    for (unsigned k = 0; k < 3; k++) {
        unsigned n = random_drive(1U, 10000.0);
        all_ok &= row("10 m random (seed 1)", n, rates[k]);
    }
    printf("calls: odom_tick %lu, odom_take_increment %lu\n", g_ticks_called, g_takes_called);
    printf("%s\n", all_ok ? "all rows within target" : "TARGET MISSED");
    return all_ok ? 0 : 1;
}
