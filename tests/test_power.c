/* SPDX-License-Identifier: MIT */
/* Battery percentage and power bits (behaviour.md §7, protocol.md §9.4).
 * Expectations are computed by hand from the default table (12000 + 480 mV per
 * 10 %, so 48 mV per point) or with a double model of the tau = 10 s filter
 * written here; never taken from the code under test. Requirement ids in the
 * test names. Samples arrive every 10 ms, as from the control tick. */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>

#include <cmocka.h>

#include "proto/msg.h"
#include "proto/sb_defs.h"
#include "slambase/power.h"

#define T0 1000u
#define T_WRAP 0xFFFFFF00u
#define TICK_MS 10u

static const uint16_t TABLE[11] = {12000u, 12480u, 12960u, 13440u, 13920u, 14400u,
                                   14880u, 15360u, 15840u, 16320u, 16800u};

static power_t P;
static uint32_t g_now;
static uint32_t g_t0;

static power_in_t volt(uint16_t mv)
{
    power_in_t in = {0};
    in.valid = true;
    in.voltage_mv = mv;
    in.soc_pct = POWER_PCT_NONE;
    return in;
}

static power_in_t invalid_in(void)
{
    power_in_t in = volt(14400u);
    in.valid = false;
    return in;
}

/* power_init + power_boot with 8 copies of *s; returns power_boot's answer. */
static bool boot_ext(const power_in_t *s, uint32_t t0, bool ext, uint8_t saved)
{
    power_init(&P, TABLE, 100u, ext, 50u);
    power_in_t b[8];
    for (unsigned i = 0; i < 8u; i++) {
        b[i] = *s;
    }
    g_now = t0;
    g_t0 = t0;
    return power_boot(&P, b, 8u, saved, t0);
}

static bool boot_at(uint16_t mv, uint32_t t0)
{
    power_in_t s = volt(mv);
    return boot_ext(&s, t0, false, POWER_PCT_NONE);
}

static void step(const power_in_t *in)
{
    g_now += TICK_MS;
    power_update(&P, in, g_now);
}

/* Steps until g_now - g_t0 == t_ms (t_ms a multiple of 10, in the future). */
static void run_until(const power_in_t *in, uint32_t t_ms)
{
    while ((uint32_t)(g_now - g_t0) != t_ms) {
        step(in);
    }
}

/* Steps until g_now - t_first == d_ms. */
static void run_since(const power_in_t *in, uint32_t t_first, uint32_t d_ms)
{
    while ((uint32_t)(g_now - t_first) != d_ms) {
        step(in);
    }
}

/* One step; returns its time (the first sample of a new input level). */
static uint32_t step_t(const power_in_t *in)
{
    step(in);
    return g_now;
}

static void run_ms(const power_in_t *in, uint32_t ms)
{
    for (uint32_t k = 0; k < ms / TICK_MS; k++) {
        step(in);
    }
}

/* ---- PW-4 map ------------------------------------------------------------- */

static void test_PW_4_table_map(void **state)
{
    (void)state;
    assert_int_equal(power_pct_from_mv(TABLE, 14400u), 50);
    assert_int_equal(power_pct_from_mv(TABLE, 12000u), 0);
    assert_int_equal(power_pct_from_mv(TABLE, 9000u), 0);
    assert_int_equal(power_pct_from_mv(TABLE, 16800u), 100);
    assert_int_equal(power_pct_from_mv(TABLE, 20000u), 100);
    assert_int_equal(power_pct_from_mv(TABLE, 12480u), 10);
    assert_int_equal(power_pct_from_mv(TABLE, 12024u), 1);  /* 0.5 -> 1 (half up) */
    assert_int_equal(power_pct_from_mv(TABLE, 12023u), 0);  /* 0.479 */
    assert_int_equal(power_pct_from_mv(TABLE, 14352u), 49); /* 49.0 */
    assert_int_equal(power_pct_from_mv(TABLE, 16775u), 99); /* 99.48 */
    assert_int_equal(power_pct_from_mv(TABLE, 16776u), 100); /* 99.5 */
}

/* ---- PW-3 load compensation and filter ------------------------------------ */

static void test_PW_3_load_compensation(void **state)
{
    (void)state;
    assert_int_equal(power_voc_mv(14300u, 1000, 100u), 14400u);  /* 1 A * 100 mOhm */
    assert_int_equal(power_voc_mv(14500u, -1000, 100u), 14400u); /* charging */
    assert_int_equal(power_voc_mv(14300u, 1000, 0u), 14300u);
    assert_int_equal(power_voc_mv(100u, -100000, 1000u), 0u);        /* clamped */
    assert_int_equal(power_voc_mv(65000u, 100000, 1000u), 65535u);   /* clamped */
    /* beyond +-32767 mA (64-bit product), rounding half away from zero */
    assert_int_equal(power_voc_mv(14300u, 40000, 1u), 14340u);  /* 40.000 mV */
    assert_int_equal(power_voc_mv(14300u, 32768, 1u), 14333u);  /* 32.768 -> 33 */
    assert_int_equal(power_voc_mv(14300u, -32768, 1u), 14267u); /* -32.768 -> -33 */
    assert_int_equal(power_voc_mv(14300u, 33500, 1u), 14334u);  /* 33.5 -> 34 */
    assert_int_equal(power_voc_mv(14300u, -33500, 1u), 14266u); /* -33.5 -> -34 */
    assert_int_equal(power_voc_mv(14300u, 33499, 1u), 14333u);  /* 33.499 -> 33 */
    assert_int_equal(power_voc_mv(14300u, 40000, 1000u), 54300u);   /* 40 V drop */
    assert_int_equal(power_voc_mv(14300u, -40000, 1000u), 0u);      /* clamped */
    assert_int_equal(power_voc_mv(0u, INT32_MAX, 65535u), 65535u);  /* 2^47 uV */
    assert_int_equal(power_voc_mv(65535u, INT32_MIN, 65535u), 0u);

    power_in_t s = volt(14300u);
    s.current_ma = 1000;
    assert_true(boot_ext(&s, T0, false, POWER_PCT_NONE));
    assert_int_equal(power_filtered_mv(&P), 14400u);
    assert_int_equal(power_pct(&P), 50);

    /* Without R_int: 14300 mV is (380 / 480) * 10 + 40 = 47.9 -> 48 %. */
    power_init(&P, TABLE, 0u, false, 50u);
    power_in_t b[8] = {s, s, s, s, s, s, s, s};
    assert_true(power_boot(&P, b, 8u, POWER_PCT_NONE, T0));
    assert_int_equal(power_pct(&P), 48);

    /* the boot mean rounds half up: (4 * 14300 + 4 * 14303 + 4) / 8 = 14302 */
    power_in_t hi = volt(14303u);
    power_in_t mix[8] = {s, hi, s, hi, s, hi, s, hi};
    power_init(&P, TABLE, 0u, false, 50u);
    assert_true(power_boot(&P, mix, 8u, POWER_PCT_NONE, T0));
    assert_int_equal(power_filtered_mv(&P), 14302u);
    /* (5 * 14300 + 3 * 14303 + 4) / 8 = 14301 (14301.125) */
    power_in_t mix2[8] = {s, hi, s, hi, s, hi, s, s};
    power_init(&P, TABLE, 0u, false, 50u);
    assert_true(power_boot(&P, mix2, 8u, POWER_PCT_NONE, T0));
    assert_int_equal(power_filtered_mv(&P), 14301u);
}

/* Discrete model: the n-th sample after the step at the tau = 10 s, 10 ms rate. */
static double model_step_fraction(double t_s)
{
    return 1.0 - exp(-t_s / 10.0);
}

static void test_PW_3_filter_tau_10s(void **state)
{
    (void)state;
    boot_at(14000u, T0);
    power_in_t hi = volt(15000u);
    run_until(&hi, 5000u);
    /* Tolerance: 1 mV of quantisation plus the forward-Euler error of 1000
     * steps of dt / tau = 0.001 against the continuous exponential. */
    double euler_err_mv = 1000.0 * fabs(pow(1.0 - 0.001, 1000.0) - exp(-1.0));
    double tol_mv = 1.0 + euler_err_mv;
    double expect5 = 14000.0 + 1000.0 * model_step_fraction(5.0);
    assert_true(fabs((double)power_filtered_mv(&P) - expect5) <= tol_mv);
    run_until(&hi, 10000u);
    double expect10 = 14000.0 + 1000.0 * model_step_fraction(10.0); /* 63.2 % */
    double got = (double)power_filtered_mv(&P);
    if (fabs(got - expect10) > tol_mv) {
        fail_msg("filtered %.0f mV, expected %.2f +- %.2f", got, expect10, tol_mv);
    }
    /* And clearly not an unfiltered or a much faster/slower filter. */
    assert_true(got > 14600.0 && got < 14660.0);
}

static void test_PW_3_filter_converges_exactly(void **state)
{
    (void)state;
    boot_at(14000u, T0);
    power_in_t hi = volt(15000u);
    run_ms(&hi, 200000u); /* 20 tau */
    assert_int_equal(power_filtered_mv(&P), 15000u);
    power_in_t lo = volt(13000u);
    run_ms(&lo, 200000u);
    assert_int_equal(power_filtered_mv(&P), 13000u);
    /* A 1 mV step: 1 * 10 / 10000 truncates to 0 every sample; only a carried
     * remainder gets there. */
    power_in_t one = volt(13001u);
    run_ms(&one, 60000u);
    assert_int_equal(power_filtered_mv(&P), 13001u);
    run_ms(&one, 60000u);
    assert_int_equal(power_filtered_mv(&P), 13001u); /* and stays */
}

/* ---- PW-2 boot ------------------------------------------------------------ */

static void test_PW_2_boot_from_8_valid_samples(void **state)
{
    (void)state;
    power_init(&P, TABLE, 100u, false, 50u);
    power_in_t b[8];
    for (unsigned i = 0; i < 8u; i++) {
        b[i] = volt((i % 2u) != 0u ? 16500u : 16100u);
    }
    /* Mean 16300 mV: 80 % at 15840, 90 % at 16320, so 80 + 4600 / 480 = 89.58 -> 90. */
    assert_true(power_boot(&P, b, 8u, 20u, T0));
    assert_int_equal(power_filtered_mv(&P), 16300u);
    assert_int_equal(power_pct(&P), 90);
    assert_false(power_monitor_fault(&P, T0));
    assert_int_equal(power_saved_pct(&P), 90);

    /* 7 valid and one invalid are not enough: the saved value is reported. */
    power_init(&P, TABLE, 100u, false, 50u);
    b[3].valid = false;
    assert_false(power_boot(&P, b, 8u, 20u, T0));
    assert_int_equal(power_pct(&P), 20);
    assert_true(power_monitor_fault(&P, T0));
}

static void test_PW_2_boot_without_measurement(void **state)
{
    (void)state;
    power_in_t bad = invalid_in();
    assert_false(boot_ext(&bad, T0, false, 73u));
    assert_int_equal(power_pct(&P), 73);
    assert_true(power_monitor_fault(&P, T0));
    assert_int_equal(power_saved_pct(&P), POWER_PCT_NONE); /* never save the fallback */

    assert_false(boot_ext(&bad, T0, false, POWER_PCT_NONE));
    assert_int_equal(power_pct(&P), 50);
    assert_true(power_monitor_fault(&P, T0));

    /* A plausibility failure (0 mV while "valid") is no measurement either. */
    power_in_t zero = volt(0u);
    assert_false(boot_ext(&zero, T0, false, 64u));
    assert_int_equal(power_pct(&P), 64);

    /* Then the monitor recovers: 8 valid samples set filter and report. */
    assert_false(boot_ext(&bad, T0, false, 73u));
    power_in_t ok = volt(14400u);
    run_ms(&ok, 70u); /* 7 samples */
    assert_int_equal(power_pct(&P), 73);
    assert_false(power_monitor_fault(&P, g_now)); /* a valid sample clears it */
    step(&ok);                                    /* the 8th */
    assert_int_equal(power_pct(&P), 50);
    assert_int_equal(power_filtered_mv(&P), 14400u);
    assert_int_equal(power_saved_pct(&P), 50);
}

static void test_PW_2_never_placeholder_zero(void **state)
{
    (void)state;
    power_in_t bad = invalid_in();
    assert_false(boot_ext(&bad, T0, false, 0u));
    assert_int_equal(power_pct(&P), 1); /* a saved 0 is not an end point we know */
    power_init(&P, TABLE, 100u, false, 0u);
    assert_int_equal(power_pct(&P), 1);
    /* Booting below the 0 % point: 1 %, since 0 % needs 10 s (PW-6). */
    assert_true(boot_at(11500u, T0));
    assert_int_equal(power_pct(&P), 1);
    /* power_update alone (no power_boot) never reports 0 before 8 samples. */
    power_init(&P, TABLE, 100u, false, 50u);
    power_in_t ok = volt(13000u); /* 20.8 -> 21 % */
    g_now = T0;
    for (unsigned i = 0; i < 7u; i++) {
        step(&ok);
        assert_int_equal(power_pct(&P), 50);
    }
    step(&ok);
    assert_int_equal(power_pct(&P), 21);
}

/* ---- PW-1 fuel gauge ------------------------------------------------------ */

static void test_PW_1_fuel_gauge_wins(void **state)
{
    (void)state;
    power_in_t g = volt(14400u);
    g.soc_pct = 42u;
    assert_true(boot_ext(&g, T0, false, POWER_PCT_NONE));
    assert_int_equal(power_pct(&P), 42);
    g.soc_pct = 43u;
    step(&g);
    assert_int_equal(power_pct(&P), 43); /* the gauge is used as is */
    /* Out-of-range gauge value: invalid measurement, report held. */
    g.soc_pct = 150u;
    run_ms(&g, 1990u);
    assert_int_equal(power_pct(&P), 43);
    assert_false(power_monitor_fault(&P, g_now));
    step(&g);
    assert_true(power_monitor_fault(&P, g_now));
}

/* ---- PW-5 hysteresis ------------------------------------------------------ */

static void test_PW_5_one_point_dip_never_moves(void **state)
{
    (void)state;
    boot_at(14400u, T0);
    power_in_t dip = volt(14352u); /* exactly 49.0 % */
    for (unsigned k = 0; k < 30000u; k++) { /* 300 s, discharging */
        step(&dip);
        assert_int_equal(power_pct(&P), 50);
    }
    dip.dc_present = true; /* not discharging: both directions allowed */
    for (unsigned k = 0; k < 30000u; k++) {
        step(&dip);
        assert_int_equal(power_pct(&P), 50);
    }
}

/* 14400 -> 14256 mV (47.0 %) while discharging. The estimate rounds to 48
 * after about 7.1 s (14327 mV) and to 47 after about 18.3 s (14279 mV); the
 * report may move at 10 s and 20 s after the boot (once every 10 s), and stops
 * at 48, one point from the estimate. */
static void three_point_drop(uint32_t t0)
{
    boot_at(14400u, t0);
    power_in_t low = volt(14256u);
    run_until(&low, 9990u);
    assert_int_equal(power_pct(&P), 50);
    step(&low);
    assert_int_equal(power_pct(&P), 49);
    run_until(&low, 19990u);
    assert_int_equal(power_pct(&P), 49);
    step(&low);
    assert_int_equal(power_pct(&P), 48);
    run_until(&low, 300000u);
    assert_int_equal(power_pct(&P), 48);
}

static void test_PW_5_three_point_drop_one_per_10s(void **state)
{
    (void)state;
    three_point_drop(T0);
}

static void rate_once_per_10s(uint32_t t0)
{
    boot_at(14400u, t0);
    power_in_t low = volt(13968u); /* 41 %: 9 points, below the 10-point jump */
    run_until(&low, 60000u);      /* filter settled to within 0.2 mV */
    uint8_t r = power_pct(&P);
    uint32_t last_change = g_now;
    unsigned changes = 0;
    while (power_pct(&P) > 42u && (uint32_t)(g_now - g_t0) < 400000u) {
        step(&low);
        if (power_pct(&P) != r) {
            assert_int_equal(power_pct(&P), r - 1);           /* one point */
            assert_true(sb_elapsed(g_now, last_change, 10000u)); /* not sooner */
            if (changes > 0u) {
                assert_int_equal(g_now - last_change, 10000u); /* and not later */
            }
            r = power_pct(&P);
            last_change = g_now;
            changes++;
        }
    }
    assert_int_equal(power_pct(&P), 42);
    run_ms(&low, 100000u);
    assert_int_equal(power_pct(&P), 42); /* one point off: dead band */
}

static void test_PW_5_rate_once_per_10s(void **state)
{
    (void)state;
    rate_once_per_10s(T0);
}

static void test_PW_5_no_ratchet_on_dips_while_discharging(void **state)
{
    (void)state;
    boot_at(14400u, T0);
    power_in_t rest = volt(14400u);
    /* Uncompensated 200 mV sag for 2 s every 20 s: the filter moves at most
     * 200 * (1 - e^-0.2) = 36 mV = 0.75 point, so the estimate is 49 or 50. */
    power_in_t sag = volt(14200u);
    for (unsigned cycle = 0; cycle < 20u; cycle++) {
        for (unsigned k = 0; k < 200u; k++) {
            step(&sag);
            assert_int_equal(power_pct(&P), 50);
        }
        for (unsigned k = 0; k < 1800u; k++) {
            step(&rest);
            assert_int_equal(power_pct(&P), 50);
        }
    }
    run_ms(&rest, 200000u); /* settle (exactly, PW-3) */
    assert_int_equal(power_filtered_mv(&P), 14400u);
    /* Measured load: 3 A * 100 mOhm = 300 mV sag, fully compensated. */
    power_in_t load = volt(14100u);
    load.current_ma = 3000;
    for (unsigned cycle = 0; cycle < 10u; cycle++) {
        for (unsigned k = 0; k < 500u; k++) {
            step(&load);
            assert_int_equal(power_filtered_mv(&P), 14400u);
        }
        for (unsigned k = 0; k < 500u; k++) {
            step(&rest);
        }
    }
    assert_int_equal(power_pct(&P), 50);
}

static void test_PW_5_direction_rules(void **state)
{
    (void)state;
    /* Discharging: a rise of 5 points (14640 mV = 55 %) never raises it. */
    boot_at(14400u, T0);
    power_in_t up = volt(14640u);
    for (unsigned k = 0; k < 12000u; k++) {
        step(&up);
        assert_int_equal(power_pct(&P), 50);
    }
    /* Charging: a fall of 5 points (14160 mV = 45 %) never lowers it. */
    boot_at(14400u, T0);
    power_in_t down = volt(14160u);
    down.charger_active = true;
    for (unsigned k = 0; k < 12000u; k++) {
        step(&down);
        assert_int_equal(power_pct(&P), 50);
    }
    /* DC present, not charging: it follows, up to one point off. */
    boot_at(14400u, T0);
    up.dc_present = true;
    run_ms(&up, 120000u);
    assert_int_equal(power_pct(&P), 54);
}

/* 16000 mV = 83.3 -> 83 %. Discharging, so no step up; the difference
 * reaches 10 points when the filter passes 14856 mV (59.5 %), at
 * -10 * ln(1 - 456 / 1600) = 3.36 s; the jump follows 60 s later. */
static void swap_jump(uint32_t t0)
{
    boot_at(14400u, t0);
    power_in_t swap = volt(16000u);
    run_until(&swap, 63000u);
    assert_int_equal(power_pct(&P), 50);
    run_until(&swap, 64000u);
    assert_int_equal(power_pct(&P), 83);
}

static void test_PW_5_swap_jump_after_60s(void **state)
{
    (void)state;
    swap_jump(T0);
    power_in_t swap = volt(16000u);

    /* 50 s of a 10+ point difference, then back: no jump. */
    boot_at(14400u, T0);
    run_until(&swap, 50000u);
    power_in_t back = volt(14400u);
    for (unsigned k = 0; k < 20000u; k++) {
        step(&back);
        assert_int_equal(power_pct(&P), 50);
    }
}

/* ---- PW-6 end points ------------------------------------------------------ */

/* 12300 mV = 6.25 -> 6 %. Empty from the first update (t = 10 ms). */
static void zero_after_10s(uint32_t t0)
{
    boot_at(12300u, t0);
    power_in_t empty = volt(11900u);
    run_until(&empty, 10000u); /* 9.99 s below */
    assert_int_not_equal(power_pct(&P), 0);
    step(&empty); /* 10.00 s below */
    assert_int_equal(power_pct(&P), 0);
}

static void test_PW_6_zero_only_after_10s_below(void **state)
{
    (void)state;
    zero_after_10s(T0);
    power_in_t empty = volt(11900u);

    /* One sample above the 0 % point at 9 s restarts the 10 s. */
    boot_at(12300u, T0);
    run_until(&empty, 9000u);
    power_in_t blip = volt(12100u);
    step(&blip); /* t = 9010 */
    run_until(&empty, 19010u); /* below since 9020: 9.99 s */
    assert_int_not_equal(power_pct(&P), 0);
    step(&empty);
    assert_int_equal(power_pct(&P), 0);

    /* An estimate that rounds to 0 above the 0 % point is not 0 %: 12010 mV
     * (0.2 %) for 120 s; the 10-point difference from 20 % makes it jump at
     * about 60 s, to 1. */
    boot_at(12960u, T0); /* 20 % */
    power_in_t near = volt(12010u);
    for (unsigned k = 0; k < 12000u; k++) {
        step(&near);
        assert_int_not_equal(power_pct(&P), 0);
    }
    assert_int_equal(power_pct(&P), 1);

    /* Invalid samples are not "below": they restart it too. */
    boot_at(12300u, T0);
    run_until(&empty, 5000u);
    power_in_t bad = invalid_in();
    step(&bad);
    run_until(&empty, 15000u);
    assert_int_not_equal(power_pct(&P), 0);
}

static void test_PW_6_hundred_only_at_99_5_or_termination(void **state)
{
    (void)state;
    assert_true(boot_at(16775u, T0)); /* 99.48 % */
    assert_int_equal(power_pct(&P), 99);
    assert_true(boot_at(16776u, T0)); /* 99.50 % */
    assert_int_equal(power_pct(&P), 100);

    /* Charging to 99.375 % (16770 mV) without termination: never 100. */
    boot_at(16500u, T0); /* 93.75 -> 94 % */
    power_in_t in = volt(16770u);
    in.dc_present = true;
    for (unsigned k = 0; k < 30000u; k++) {
        step(&in);
        assert_true(power_pct(&P) <= 99u);
    }
    assert_true(power_pct(&P) >= 97u);
    in.charge_done = true; /* termination */
    step(&in);
    assert_int_equal(power_pct(&P), 100);

    /* From 99 with the estimate at 100 (16800 mV): the last point needs only 1. */
    boot_at(16775u, T0);
    in = volt(16800u);
    in.dc_present = true;
    run_until(&in, 9990u);
    assert_int_equal(power_pct(&P), 99);
    step(&in);
    assert_int_equal(power_pct(&P), 100);
    /* ...but not while discharging. */
    boot_at(16775u, T0);
    in.dc_present = false;
    run_ms(&in, 60000u);
    assert_int_equal(power_pct(&P), 99);
}

/* ---- PW-8 / PW-9 bits ----------------------------------------------------- */

/* Timings count from the first sample showing the new level: "for 100 ms"
 * means the sample taken 100 ms after it. */
static void test_PW_8_dc_connected_debounce(void **state)
{
    (void)state;
    boot_at(14400u, T0);
    power_in_t in = volt(14400u);
    in.dc_present = true;
    uint32_t t = step_t(&in);
    run_since(&in, t, 90u);
    assert_int_equal(power_status_bits(&P), 0);
    step(&in); /* 100 ms */
    assert_int_equal(power_status_bits(&P), MSG_POWER_DC_CONNECTED);
    in.dc_present = false;
    t = step_t(&in);
    run_since(&in, t, 190u); /* a drop-out shorter than 200 ms is bridged */
    assert_int_equal(power_status_bits(&P), MSG_POWER_DC_CONNECTED);
    in.dc_present = true;
    step(&in);
    in.dc_present = false;
    t = step_t(&in);
    run_since(&in, t, 190u);
    assert_int_equal(power_status_bits(&P), MSG_POWER_DC_CONNECTED);
    step(&in); /* 200 ms */
    assert_int_equal(power_status_bits(&P), 0);
    /* A 90 ms pulse never asserts it. */
    in.dc_present = true;
    t = step_t(&in);
    run_since(&in, t, 90u);
    in.dc_present = false;
    run_ms(&in, 500u);
    assert_int_equal(power_status_bits(&P), 0);
}

static void test_PW_8_on_dock_debounce(void **state)
{
    (void)state;
    power_in_t in = volt(14400u);
    boot_ext(&in, T0, true, POWER_PCT_NONE);
    in.dock_power = true;
    in.dock_contact = true;
    uint32_t t = step_t(&in);
    run_since(&in, t, 190u);
    assert_int_equal(power_status_bits(&P), MSG_POWER_DOCK_CONTACTED); /* not yet stable */
    step(&in);                                                        /* 200 ms */
    assert_int_equal(power_status_bits(&P), MSG_POWER_ON_DOCK);
    in.dock_power = false;
    in.dock_contact = false;
    t = step_t(&in);
    run_since(&in, t, 90u);
    assert_int_equal(power_status_bits(&P), MSG_POWER_ON_DOCK);
    step(&in); /* 100 ms */
    assert_int_equal(power_status_bits(&P), 0);
    /* Contacts bouncing with power: never 0x04 while it bounces every 150 ms. */
    in.dock_power = true;
    for (unsigned k = 0; k < 20u; k++) {
        in.dock_contact = (k % 2u) == 0u;
        run_ms(&in, 150u);
        assert_int_equal(power_status_bits(&P) & MSG_POWER_ON_DOCK, 0);
    }
}

static void test_PW_8_charging_debounce(void **state)
{
    (void)state;
    /* By the charger signal: 2 s on, off at once when it goes inactive. */
    boot_at(14400u, T0);
    power_in_t in = volt(14400u);
    in.charger_active = true;
    uint32_t t = step_t(&in);
    run_since(&in, t, 1990u);
    assert_int_equal(power_status_bits(&P) & MSG_POWER_CHARGING, 0);
    step(&in);
    assert_int_equal(power_status_bits(&P), MSG_POWER_CHARGING);
    in.charger_active = false;
    step(&in);
    assert_int_equal(power_status_bits(&P), 0);

    /* By the current: >= 50 mA of charge for 2 s; 49 mA never. */
    boot_at(14400u, T0);
    in = volt(14400u);
    in.current_ma = -49;
    run_ms(&in, 5000u);
    assert_int_equal(power_status_bits(&P), 0);
    in.current_ma = -50;
    t = step_t(&in);
    run_since(&in, t, 1990u);
    assert_int_equal(power_status_bits(&P), 0);
    step(&in);
    assert_int_equal(power_status_bits(&P), MSG_POWER_CHARGING);
    /* 20 mA holds it; < 20 mA for 2 s releases it. */
    in.current_ma = -20;
    run_ms(&in, 5000u);
    assert_int_equal(power_status_bits(&P), MSG_POWER_CHARGING);
    in.current_ma = -19;
    t = step_t(&in);
    run_since(&in, t, 1990u);
    assert_int_equal(power_status_bits(&P), MSG_POWER_CHARGING);
    step(&in);
    assert_int_equal(power_status_bits(&P), 0);
    /* Discharge current is not charge. */
    in.current_ma = 2000;
    run_ms(&in, 5000u);
    assert_int_equal(power_status_bits(&P), 0);
    /* An invalid measurement's current is not evidence. */
    in = invalid_in();
    in.current_ma = -3000;
    run_ms(&in, 5000u);
    assert_int_equal(power_status_bits(&P), 0);
}

static void test_PW_9_on_dock_never_from_ir_or_contacts_alone(void **state)
{
    (void)state;
    power_in_t in = volt(14400u);
    boot_ext(&in, T0, true, POWER_PCT_NONE);
    in.dock_beacon = true;
    in.dock_contact = true; /* touching, no power */
    for (unsigned k = 0; k < 1000u; k++) {
        step(&in);
        assert_int_equal(power_status_bits(&P),
                         MSG_POWER_DOCK_DETECTED | MSG_POWER_DOCK_CONTACTED);
    }
    /* Without the extended bits: nothing at all. */
    boot_ext(&in, T0, false, POWER_PCT_NONE);
    for (unsigned k = 0; k < 1000u; k++) {
        step(&in);
        assert_int_equal(power_status_bits(&P), 0);
    }
    /* Power reported without contact is not a dock either. */
    in.dock_contact = false;
    in.dock_power = true;
    run_ms(&in, 1000u);
    assert_int_equal(power_status_bits(&P), 0);
}

static void test_PW_8_extended_bits_and_reserved(void **state)
{
    (void)state;
    power_in_t in = volt(14400u);
    boot_ext(&in, T0, true, POWER_PCT_NONE);
    /* DOCK_DETECTED: held 260 ms after the last beacon. */
    in.dock_beacon = true;
    step(&in);
    assert_int_equal(power_status_bits(&P), MSG_POWER_DOCK_DETECTED);
    in.dock_beacon = false;
    run_ms(&in, 250u);
    assert_int_equal(power_status_bits(&P), MSG_POWER_DOCK_DETECTED);
    step(&in); /* 260 ms */
    assert_int_equal(power_status_bits(&P), 0);
    /* DOCK_NEGOTIATING until charging has begun. */
    in.dock_negotiating = true;
    in.charger_active = true;
    uint32_t t = step_t(&in);
    assert_int_equal(power_status_bits(&P), MSG_POWER_DOCK_NEGOTIATING);
    run_since(&in, t, 1990u);
    assert_int_equal(power_status_bits(&P), MSG_POWER_DOCK_NEGOTIATING);
    step(&in);
    assert_int_equal(power_status_bits(&P), MSG_POWER_CHARGING);
    /* Everything on: 0xC0 stays 0, and 0x38 only with the extended bits. */
    in = volt(14400u);
    in.dc_present = in.dock_power = in.dock_contact = in.charger_active = true;
    in.dock_beacon = in.dock_negotiating = in.charge_done = true;
    in.current_ma = -3000;
    boot_ext(&in, T0, true, POWER_PCT_NONE);
    for (unsigned k = 0; k < 300u; k++) {
        step(&in);
        assert_int_equal(power_status_bits(&P) & 0xC0u, 0);
    }
    assert_int_equal(power_status_bits(&P), MSG_POWER_CHARGING | MSG_POWER_DC_CONNECTED |
                                                MSG_POWER_ON_DOCK | MSG_POWER_DOCK_DETECTED);
    boot_ext(&in, T0, false, POWER_PCT_NONE);
    for (unsigned k = 0; k < 300u; k++) {
        step(&in);
        assert_int_equal(power_status_bits(&P) & 0xF8u, 0);
    }
    /* A zero-initialised sample: invalid, every signal absent. */
    power_in_t z = {0};
    boot_ext(&z, T0, true, 42u);
    run_ms(&z, 3000u);
    assert_int_equal(power_status_bits(&P), 0);
    assert_int_equal(power_pct(&P), 42);
    assert_true(power_monitor_fault(&P, g_now));
}

/* ---- TM-2 wrap ------------------------------------------------------------ */

static void test_TM_2_wrap_around(void **state)
{
    (void)state;
    three_point_drop(T_WRAP);          /* both steps fall after the wrap */
    rate_once_per_10s(T_WRAP - 65000u); /* steps every 10 s across the wrap */
    swap_jump(T_WRAP - 30000u);         /* the 60 s run across the wrap */
    zero_after_10s(T_WRAP - 5000u);     /* the 10 s below across the wrap */

    boot_at(14400u, T_WRAP);
    power_in_t in = volt(14400u);
    run_until(&in, 200u); /* 0xFFFFFFC8 */
    in.dc_present = true;
    run_until(&in, 300u); /* first true sample at 210 */
    assert_int_equal(power_status_bits(&P), 0);
    step(&in); /* 310: 0x00000036 after the wrap */
    assert_true(g_now < 0x100u);
    assert_int_equal(power_status_bits(&P), MSG_POWER_DC_CONNECTED);

    /* Monitor fault across the wrap. */
    boot_at(14400u, T_WRAP - 1000u);
    power_in_t bad = invalid_in();
    run_until(&bad, 1990u);
    assert_false(power_monitor_fault(&P, g_now));
    step(&bad);
    assert_true(power_monitor_fault(&P, g_now));
}

/* ---- HE-1 POWER conditions ------------------------------------------------ */

static void test_HE_1_monitor_fault_after_2s_invalid(void **state)
{
    (void)state;
    boot_at(14400u, T0);
    power_in_t ok = volt(14400u);
    run_ms(&ok, 1000u);
    assert_false(power_monitor_fault(&P, g_now));
    power_in_t bad = invalid_in();
    bad.voltage_mv = 9000u; /* would be 0 % if it were used */
    uint32_t t_bad = g_now;
    for (unsigned k = 0; k < 199u; k++) { /* last valid at t_bad: fault at +2000 */
        step(&bad);
        assert_false(power_monitor_fault(&P, g_now));
    }
    step(&bad);
    assert_int_equal(g_now - t_bad, 2000u);
    assert_true(power_monitor_fault(&P, g_now));
    run_ms(&bad, 20000u);
    assert_true(power_monitor_fault(&P, g_now));
    assert_int_equal(power_pct(&P), 50);               /* held */
    assert_int_equal(power_filtered_mv(&P), 14400u); /* held */
    step(&ok);
    assert_false(power_monitor_fault(&P, g_now));

    /* Implausible "valid" voltages count as invalid. */
    power_in_t rail = volt(30000u); /* above 1.5 x 16.8 V */
    run_ms(&rail, 2000u);
    assert_true(power_monitor_fault(&P, g_now));
    assert_int_equal(power_pct(&P), 50);
}

static void test_HE_1_overcurrent_500ms(void **state)
{
    (void)state;
    boot_at(14400u, T0);
    power_in_t in = volt(15400u); /* V_oc of 15400 - 1000 at 10 A: 14400 */
    in.current_ma = 10000;
    uint32_t t = step_t(&in);
    while (g_now - t < 500u) {
        assert_false(power_overcurrent(&P, 10000u, g_now));
        step(&in);
    }
    assert_true(power_overcurrent(&P, 10000u, g_now)); /* 500 ms after the first */
    in.current_ma = 9999;
    step(&in);
    assert_false(power_overcurrent(&P, 10000u, g_now));
    in.current_ma = 10000;
    t = step_t(&in);
    run_since(&in, t, 490u);
    assert_false(power_overcurrent(&P, 10000u, g_now));
    step(&in);
    assert_true(power_overcurrent(&P, 10000u, g_now));
    /* A charge current of the same size is not over-current (discharge only). */
    boot_at(14400u, T0);
    in.current_ma = -20000;
    run_ms(&in, 2000u);
    assert_false(power_overcurrent(&P, 10000u, g_now));
    /* A new limit restarts the window against it. */
    boot_at(14400u, T0);
    in.current_ma = 6000;
    run_ms(&in, 1000u);
    assert_false(power_overcurrent(&P, 5000u, g_now)); /* stores 5000, restarts */
    t = g_now + TICK_MS;                              /* timing restarts at the next sample */
    run_since(&in, t, 490u);
    assert_false(power_overcurrent(&P, 5000u, g_now));
    step(&in);
    assert_true(power_overcurrent(&P, 5000u, g_now));
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_PW_4_table_map),
        cmocka_unit_test(test_PW_3_load_compensation),
        cmocka_unit_test(test_PW_3_filter_tau_10s),
        cmocka_unit_test(test_PW_3_filter_converges_exactly),
        cmocka_unit_test(test_PW_2_boot_from_8_valid_samples),
        cmocka_unit_test(test_PW_2_boot_without_measurement),
        cmocka_unit_test(test_PW_2_never_placeholder_zero),
        cmocka_unit_test(test_PW_1_fuel_gauge_wins),
        cmocka_unit_test(test_PW_5_one_point_dip_never_moves),
        cmocka_unit_test(test_PW_5_three_point_drop_one_per_10s),
        cmocka_unit_test(test_PW_5_rate_once_per_10s),
        cmocka_unit_test(test_PW_5_no_ratchet_on_dips_while_discharging),
        cmocka_unit_test(test_PW_5_direction_rules),
        cmocka_unit_test(test_PW_5_swap_jump_after_60s),
        cmocka_unit_test(test_PW_6_zero_only_after_10s_below),
        cmocka_unit_test(test_PW_6_hundred_only_at_99_5_or_termination),
        cmocka_unit_test(test_PW_8_dc_connected_debounce),
        cmocka_unit_test(test_PW_8_on_dock_debounce),
        cmocka_unit_test(test_PW_8_charging_debounce),
        cmocka_unit_test(test_PW_9_on_dock_never_from_ir_or_contacts_alone),
        cmocka_unit_test(test_PW_8_extended_bits_and_reserved),
        cmocka_unit_test(test_TM_2_wrap_around),
        cmocka_unit_test(test_HE_1_monitor_fault_after_2s_invalid),
        cmocka_unit_test(test_HE_1_overcurrent_500ms),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
