/* SPDX-License-Identifier: MIT */
/* QEMU instruction-count benchmark (SB_QEMU), run with -icount shift=0:
 * netduinoplus2's TIM2 then counts one tick per guest instruction
 * (qemu-cortex-m.md §8.2), so the image measures itself exactly.
 *
 *  exchange: SET_V_AND_GET_DEADRECKON (frames.tsv E7) from the first request
 *            byte entering the RX ring (the ISR's push) to the last answer
 *            byte queued in the TX ring, interrupts masked, TX captured;
 *  tick:     an app_step pass that runs the 10 ms control tick (wheels
 *            commanded by the exchange), minus an idle pass;
 *  health:   a pass that runs tick and the 100 ms health evaluation.
 * Prints the figures; exits 0 (a benchmark, not a gate).
 *
 * Built with the CAN drives (slambase-bench-can, SB_STM32_CAN): QEMU has
 * no bxCAN, so the driver is attached in bench mode (the controller counts
 * as started; the three mailboxes are RAM words written by the driver's
 * own code path, emptied when this file takes the frames between passes,
 * as the bus would some 100 us after the tick's code) and this file plays
 * the two CiA 402 drives between passes, outside the counted windows:
 * boot-up, SDO answers, and after every tick pass (its SYNC sent) the
 * frames two operational drives send per SYNC (heartbeat, TPDO1
 * statusword + position, TPDO2 velocity), as the bus brings them a few
 * hundred microseconds later. The next pass takes them into the master
 * (hal_drive_poll): that pass is reported as can_rx_pass. The tick window
 * holds the rest of the CAN work: the master's step and tick, two RPDOs
 * and a SYNC into the mailboxes (and the heartbeat every 5th tick). */
#include "fwtest.h"
#include "slambase/app.h"

#include <string.h>
#include "stm32f4/regs.h"
#ifdef SB_STM32_CAN
#include "stm32f4/motor_can.h"
#endif

#include "selftest_vectors.h"

#define TARGET_EXCHANGE 1200u
#define TARGET_TICK 1500u
#define ROUNDS 8u

static app_t s_app;
static odom_t s_od;
static uint8_t s_out[64];

/* Window markers for tools/qemu_prof (sbprof plugin): empty, distinct,
 * called outside the counted spans so they cost nothing in the figures. */
__attribute__((noinline, noipa)) void sb_prof_win0(void);
__attribute__((noinline, noipa)) void sb_prof_win1(void);
__attribute__((noinline, noipa)) void sb_prof_off(void);
__attribute__((noinline, noipa)) void sb_prof_win0(void)
{
    __asm volatile("nop");
}
__attribute__((noinline, noipa)) void sb_prof_win1(void)
{
    __asm volatile("nop\n nop");
}
__attribute__((noinline, noipa)) void sb_prof_off(void)
{
    __asm volatile("nop\n nop\n nop");
}

static uint32_t cnt(void)
{
    return REG_RD(TIM_CNT(TIM2_BASE));
}

static void counter_init(void)
{
    REG_SET(RCC_APB1ENR, RCC_APB1ENR_TIM2);
    REG_WR(TIM_PSC(TIM2_BASE), 0u);
    REG_WR(TIM_ARR(TIM2_BASE), 0xFFFFFFFFu);
    REG_WR(TIM_EGR(TIM2_BASE), TIM_EGR_UG);
    REG_WR(TIM_CR1(TIM2_BASE), TIM_CR1_CEN);
}

#ifdef SB_STM32_CAN
/* ---- two simulated drives (node ids 1 and 2) ---- */
#define OD_MAX 48u
typedef struct {
    uint16_t index;
    uint8_t sub;
    uint32_t value;
} od_entry_t;
static struct {
    od_entry_t od[2][OD_MAX];
    unsigned od_n[2];
    bool started[2];
    int32_t pos[2];
} s_drv;

static od_entry_t *od_find(unsigned node, uint16_t index, uint8_t sub, bool add)
{
    for (unsigned i = 0; i < s_drv.od_n[node]; i++) {
        if (s_drv.od[node][i].index == index && s_drv.od[node][i].sub == sub) {
            return &s_drv.od[node][i];
        }
    }
    if (!add || s_drv.od_n[node] >= OD_MAX) {
        return NULL;
    }
    od_entry_t *e = &s_drv.od[node][s_drv.od_n[node]++];
    e->index = index;
    e->sub = sub;
    e->value = 0;
    return e;
}

static void drv_send(uint16_t id, uint8_t dlc, const uint8_t *d)
{
    co_frame_t f;
    memset(&f, 0, sizeof(f));
    f.id = id;
    f.dlc = dlc;
    memcpy(f.data, d, dlc);
    (void)stm32_can_bench_rx(&f);
}

/* Answers what the master sent since the last call. */
static void drives_answer(void)
{
    co_frame_t sent[16];
    size_t n = stm32_can_bench_take(sent, 16u);
    for (size_t i = 0; i < n; i++) {
        const co_frame_t *f = &sent[i];
        if (f->id == 0x000u) { /* NMT */
            for (unsigned d = 0; d < 2u; d++) {
                if (f->data[1] != 0u && f->data[1] != d + 1u) {
                    continue;
                }
                if (f->data[0] == 0x81u || f->data[0] == 0x82u) { /* reset: boot-up */
                    s_drv.started[d] = false;
                    drv_send((uint16_t)(0x701u + d), 1u, (const uint8_t[]){0x00});
                } else if (f->data[0] == 0x01u) {
                    s_drv.started[d] = true;
                }
            }
        } else if (f->id == 0x601u || f->id == 0x602u) { /* SDO request */
            unsigned d = f->id - 0x601u;
            uint16_t index = (uint16_t)(f->data[1] | (f->data[2] << 8));
            uint8_t sub = f->data[3];
            uint8_t a[8] = {0x60, f->data[1], f->data[2], sub, 0, 0, 0, 0};
            /* 0x6061 (modes of operation display) reads back 0x6060 */
            od_entry_t *e = od_find(d, index == 0x6061u ? 0x6060u : index, sub, f->data[0] != 0x40u);
            if (f->data[0] == 0x40u) { /* upload: 4 bytes expedited */
                uint32_t v = e != NULL ? e->value : 0u;
                a[0] = 0x43;
                a[4] = (uint8_t)v;
                a[5] = (uint8_t)(v >> 8);
                a[6] = (uint8_t)(v >> 16);
                a[7] = (uint8_t)(v >> 24);
            } else if (e != NULL) { /* expedited download */
                unsigned size = 4u - ((f->data[0] >> 2) & 3u);
                uint32_t v = 0;
                for (unsigned k = 0; k < size; k++) {
                    v |= (uint32_t)f->data[4u + k] << (8u * k);
                }
                e->value = v;
            }
            drv_send((uint16_t)(0x581u + d), 8u, a);
        }
    }
}

/* What two operational drives send per SYNC. */
static void drives_sync_frames(void)
{
    for (unsigned d = 0; d < 2u; d++) {
        if (!s_drv.started[d]) {
            continue;
        }
        s_drv.pos[d] += 60;
        uint32_t u = (uint32_t)s_drv.pos[d];
        drv_send((uint16_t)(0x701u + d), 1u, (const uint8_t[]){0x05}); /* heartbeat: operational */
        const uint8_t t1[6] = {0x37, 0x02, (uint8_t)u, (uint8_t)(u >> 8), (uint8_t)(u >> 16),
                               (uint8_t)(u >> 24)}; /* statusword: operation enabled */
        drv_send((uint16_t)(0x181u + d), 6u, t1);
        const uint8_t t2[4] = {0x80, 0x17, 0x00, 0x00}; /* 6016 counts/s */
        drv_send((uint16_t)(0x281u + d), 4u, t2);
    }
}

static bool drives_online(void)
{
    return co_master_online(stm32_can_master(), 0) && co_master_online(stm32_can_master(), 1);
}
/* After a pass that ran a tick (its SYNC went out): the drives' answers,
 * as the bus brings them a few hundred microseconds later; the next pass
 * takes them (hal_drive_poll). Otherwise the SDO answers of start-up. */
#define DRIVES_AFTER_PASS(ticked)  \
    do {                           \
        drives_answer();           \
        if (ticked) {              \
            drives_sync_frames();  \
        }                          \
    } while (0)
#define SB_BENCH_CAN 1
#else
#define DRIVES_AFTER_PASS(ticked) ((void)(ticked))
#define SB_BENCH_CAN 0
#endif

static bool tick_due(void)
{
    return (int32_t)(hal_time_ms() - s_app.next_tick_ms) >= 0;
}

static bool health_due(void)
{
    return (int32_t)(hal_time_ms() - s_app.next_health_ms) >= 0;
}

static void report(const char *name, uint32_t min, uint32_t max, uint32_t target)
{
    fw_puts("BENCH ");
    fw_puts(name);
    fw_puts(" insns min=");
    fw_putu(min);
    fw_puts(" max=");
    fw_putu(max);
    if (target != 0u) {
        fw_puts(" target<=");
        fw_putu(target);
        fw_puts(max <= target ? " (within)" : " (OVER)");
    }
    fw_puts("\n");
}

typedef struct {
    uint32_t min, max;
} range_t;

static void add(range_t *r, uint32_t v)
{
    if (v < r->min) {
        r->min = v;
    }
    if (v > r->max) {
        r->max = v;
    }
}

int main(void)
{
    (void)stm32_board_init();
    stm32_uart_tx_capture(HAL_UART_CORE, true);
    counter_init();
    app_init(&s_app, NULL, APP_WATCHDOG_MS);

#ifdef SB_STM32_CAN
    stm32_can_bench_attach();
    drv_send(0x701u, 1u, (const uint8_t[]){0x00}); /* boot-up of both drives */
    drv_send(0x702u, 1u, (const uint8_t[]){0x00});
#endif
    /* settle 300 ms (power filter, first health evaluations); with CAN
     * drives until both are operational (at most 5 s) */
    uint32_t t_start = hal_time_ms();
    while ((uint32_t)(hal_time_ms() - t_start) < 300u
#ifdef SB_STM32_CAN
           || (!drives_online() && (uint32_t)(hal_time_ms() - t_start) < 5000u)
#endif
    ) {
        bool due = tick_due();
        app_step(&s_app);
        DRIVES_AFTER_PASS(due);
        (void)stm32_uart_tx_take(HAL_UART_CORE, s_out, sizeof(s_out));
    }
#ifdef SB_STM32_CAN
    fw_puts(drives_online() ? "bench: both CAN drives operational\n"
                            : "bench: FAIL (CAN drives not operational)\n");
#endif
    uint32_t pm = cpu_irq_save();
    uint32_t a = cnt();
    uint32_t b = cnt();
    cpu_irq_restore(pm);
    uint32_t overhead = b - a; /* one counter read */

    range_t ex = {UINT32_MAX, 0}, idle = {UINT32_MAX, 0}, tick = {UINT32_MAX, 0},
            health = {UINT32_MAX, 0}, canrx = {UINT32_MAX, 0};
    bool answers_waiting = false; /* the drives' answers to a SYNC, not yet taken */
    unsigned bad = 0;
    for (unsigned r = 0; r < ROUNDS; r++) {
        /* start right after a tick, so the exchange window holds none */
        while (!tick_due()) {
            app_step(&s_app);
            DRIVES_AFTER_PASS(false);
        }
        app_step(&s_app);
        DRIVES_AFTER_PASS(true);
        app_step(&s_app); /* takes the drives' answers: not in the exchange window */
        DRIVES_AFTER_PASS(false);
        (void)stm32_uart_tx_take(HAL_UART_CORE, s_out, sizeof(s_out));

        pm = cpu_irq_save();
        sb_prof_win0();
        uint32_t t0 = cnt();
        for (size_t k = 0; k < sizeof(g_bench_setv); k++) {
            stm32_uart_rx_push(HAL_UART_CORE, g_bench_setv[k]);
        }
        unsigned passes = 0;
        while (stm32_uart_tx_pending(HAL_UART_CORE) < 22u && passes < 16u) {
            app_step(&s_app);
            passes++;
        }
        uint32_t t1 = cnt();
        sb_prof_off();
        cpu_irq_restore(pm);
        size_t n = stm32_uart_tx_take(HAL_UART_CORE, s_out, sizeof(s_out));
        if (n != 22u || s_out[0] != 0x50u || s_out[1] != 18u || s_out[3] != 0x02u) {
            bad++;
        }
        add(&ex, t1 - t0 - overhead);

        /* idle pass, then the next passes that run a tick */
        for (unsigned t = 0; t < 3u;) {
            pm = cpu_irq_save(); /* freezes hal_time_ms for the pass */
            bool due = tick_due();
            bool hdue = health_due();
            if (due && !hdue) {
                sb_prof_win1();
            }
            uint32_t p0 = cnt();
            app_step(&s_app);
            uint32_t p1 = cnt();
            sb_prof_off();
            DRIVES_AFTER_PASS(due);
            cpu_irq_restore(pm);
            uint32_t c = p1 - p0 - overhead;
            bool took = answers_waiting;
            answers_waiting = SB_BENCH_CAN != 0 && due;
            if (!due && took) {
                add(&canrx, c); /* the pass that took the six frames */
            } else if (!due) {
                add(&idle, c);
            } else if (hdue) {
                add(&health, c);
                t++;
            } else {
                add(&tick, c);
                t++;
            }
            (void)stm32_uart_tx_take(HAL_UART_CORE, s_out, sizeof(s_out));
        }
    }
    /* Odometry alone (issue: exact odometry, target <= 400 per control tick):
     * a moving robot, 50 and 60 counts per tick, default geometry. */
    odom_cfg_t oc = {{10256024u, 10256024u}, 118 << 16, 800, 10u, 32u};
    odom_init(&s_od, &oc, 0u, 0u, 0u);
    odom_tick_in_t oin;
    memset(&oin, 0, sizeof(oin));
    range_t ot = {UINT32_MAX, 0}, orp = {UINT32_MAX, 0};
    for (unsigned k = 0; k < 64u; k++) {
        oin.count[0] += 50u;
        oin.count[1] += 60u;
        oin.now_ms += 10u;
        oin.cmd_mm_s[0] = 78;
        oin.cmd_mm_s[1] = 94;
        pm = cpu_irq_save();
        uint32_t o0 = cnt();
        odom_tick(&s_od, &oin);
        uint32_t o1 = cnt();
        cpu_irq_restore(pm);
        add(&ot, o1 - o0 - overhead);
        if ((k % 8u) == 7u) {
            odom_delta_t d;
            pm = cpu_irq_save();
            o0 = cnt();
            odom_take_increment(&s_od, &d);
            o1 = cnt();
            cpu_irq_restore(pm);
            add(&orp, o1 - o0 - overhead);
        }
    }
    report("odom_tick", ot.min, ot.max, 400u);
    report("odom_take_increment", orp.min, orp.max, 0u);
    report("set_v_and_get_deadreckon_exchange", ex.min, ex.max, TARGET_EXCHANGE);
    report("idle_pass", idle.min, idle.max, 0u);
    report("pass_with_control_tick", tick.min, tick.max, 0u);
    report("control_tick(pass-idle)", tick.min - idle.min, tick.max - idle.min, TARGET_TICK);
    if (health.max != 0u) {
        report("pass_with_tick_and_health", health.min, health.max, 0u);
    }
    if (canrx.max != 0u) {
        /* the drives' six frames per SYNC, taken by hal_drive_poll in the
         * first pass after the tick (counted here, not in the tick) */
        report("pass_taking_can_frames", canrx.min, canrx.max, 0u);
        report("can_rx_pass(pass-idle)", canrx.min - idle.min, canrx.max - idle.min, 0u);
    }
    fw_puts("stack high-water mark: ");
    fw_putu(stm32_stack_high_water());
    fw_puts(" bytes\n");
    fw_puts(bad == 0u ? "bench: answers OK\n" : "bench: FAIL (bad answers)\n");
    sh_exit(bad == 0u ? 0 : 1);
}
