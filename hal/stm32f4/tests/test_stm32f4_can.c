/* SPDX-License-Identifier: MIT */
/* Host tests of the bxCAN driver (can.c) and the CANopen wheel drives
 * (motor_can.c + hal/canopen) against the register fake (label mcu-fake):
 * QEMU models no CAN controller. Expected register values are computed by
 * hand from RM0090 §32.9 and board.h, frames from CiA 301 / 402. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>

#include <cmocka.h>

#include "fake_regs.h"
#include "stm32f4/board.h"
#include "stm32f4/internal.h"
#include "stm32f4/motor_can.h"
#include "stm32f4/regs.h"

static int setup(void **state)
{
    (void)state;
    fake_reset();
    assert_true(stm32_clock_init()); /* APB1 42 MHz */
    return 0;
}

static co_frame_t frame(uint16_t id, uint8_t dlc, const uint8_t *d)
{
    co_frame_t f;
    memset(&f, 0, sizeof(f));
    f.id = id;
    f.dlc = dlc;
    if (dlc > 0u) {
        memcpy(f.data, d, dlc);
    }
    return f;
}

static void advance_ms(unsigned ms)
{
    for (unsigned i = 0; i < ms; i++) {
        stm32_systick_isr();
    }
}

/* ---- bit timing ---- */

static void test_can_btr(void **state)
{
    (void)state;
    /* 42 MHz / 500 kbit/s = 84 = prescaler 6 x 14 tq: SJW 1 (0 << 24),
     * TS2 2 (1 << 20), TS1 11 (10 << 16), BRP 6 (5) */
    assert_int_equal(stm32_can_btr(42000000u, 500000u), 0x001A0005u);
    /* HSI fallback 16 MHz: 32 = 2 x 16 tq, TS1 13 (12 << 16), BRP 2 (1) */
    assert_int_equal(stm32_can_btr(16000000u, 500000u), 0x001C0001u);
    /* 1 Mbit/s at 42 MHz: 42 = 3 x 14 */
    assert_int_equal(stm32_can_btr(42000000u, 1000000u), 0x001A0002u);
    /* 250 kbit/s at 42 MHz: 168 = 12 x 14 (16 does not divide 168) */
    assert_int_equal(stm32_can_btr(42000000u, 250000u), 0x001A000Bu);
    assert_int_equal(stm32_can_btr(42000000u, 333333u), 0u);
    assert_int_equal(stm32_can_btr(42000000u, 0u), 0u);
}

/* ---- init ---- */

static void test_can_init_registers(void **state)
{
    (void)state;
    assert_true(stm32_can_init());
    assert_int_equal(stm32_can_state(), STM32_CAN_ACTIVE);
    assert_true(stm32_can_usable());
    assert_int_equal(fake_peek(RCC_APB1ENR) & (1u << 25), 1u << 25);
    /* PB8/PB9 alternate function (MODER 2), AF9 in AFRH, PB8 pulled up */
    assert_int_equal(fake_peek(GPIO_MODER(PORT_B)) & (0xFu << 16), 0xAu << 16);
    assert_int_equal(fake_peek(GPIO_AFR(PORT_B, 8u)) & 0xFFu, 0x99u);
    assert_int_equal(fake_peek(GPIO_PUPDR(PORT_B)) & (0xFu << 16), 0x1u << 16);
    assert_int_equal(fake_peek(CAN_BTR(CAN1_BASE)), 0x001A0005u);
    /* normal mode: ABOM (bit 6) | TXFP (bit 2) | DBF (bit 16), not sleeping */
    assert_int_equal(fake_peek(CAN_MCR(CAN1_BASE)), 0x00010044u);
    assert_int_equal(sb_fake_rd(CAN_MSR(CAN1_BASE)) & 3u, 0u);
    /* filter bank 0: active, 32-bit, mask mode, FIFO0, id 0, mask IDE|RTR;
     * FMR back out of init with the reset value's other bits */
    assert_int_equal(fake_peek(CAN_FMR(CAN1_BASE)), 0x2A1C0E00u);
    assert_int_equal(fake_peek(CAN_FA1R(CAN1_BASE)), 1u);
    assert_int_equal(fake_peek(CAN_FS1R(CAN1_BASE)), 1u);
    assert_int_equal(fake_peek(CAN_FM1R(CAN1_BASE)), 0u);
    assert_int_equal(fake_peek(CAN_FFA1R(CAN1_BASE)), 0u);
    assert_int_equal(fake_peek(CAN_FR1(CAN1_BASE, 0)), 0u);
    assert_int_equal(fake_peek(CAN_FR2(CAN1_BASE, 0)), 0x6u);
    /* TMEIE | FMPIE0; NVIC: CAN1_TX = 19, CAN1_RX0 = 20 */
    assert_int_equal(fake_peek(CAN_IER(CAN1_BASE)), 0x3u);
    assert_int_equal(fake_peek(NVIC_ISER(0)) & 0x00180000u, 0x00180000u);
}

static void test_can_init_no_inak_bounded(void **state)
{
    (void)state;
    g_fake.can_inak_stuck = true; /* QEMU: INAK never sets */
    assert_false(stm32_can_init()); /* returns: the wait is bounded */
    assert_int_equal(stm32_can_state(), STM32_CAN_DOWN);
    assert_false(stm32_can_usable());
    stm32_can_stats_t st;
    stm32_can_stats(&st);
    assert_int_equal(st.init_fail, STM32_CAN_FAIL_INIT_MODE);
    assert_int_equal(fake_peek(CAN_IER(CAN1_BASE)), 0u);
    assert_int_equal(fake_peek(NVIC_ISER(0)) & 0x00180000u, 0u);
    assert_int_equal(fake_peek(CAN_BTR(CAN1_BASE)), 0x01230000u); /* untouched */
    const uint8_t d[2] = {1, 2};
    co_frame_t f = frame(0x100, 2, d);
    assert_int_equal(stm32_can_tx(&f), STM32_CAN_TX_DOWN);
    stm32_can_stats(&st);
    assert_int_equal(st.tx_dropped, 1u);
    assert_int_equal(g_fake.can_tx_len, 0u);
}

static void test_can_init_bus_dominant_syncing(void **state)
{
    (void)state;
    g_fake.can_bus_dominant = true; /* no 11 recessive bits */
    assert_true(stm32_can_init());
    assert_int_equal(stm32_can_state(), STM32_CAN_SYNCING);
    assert_false(stm32_can_usable());
    g_fake.can_bus_dominant = false; /* the controller joins by itself */
    assert_int_equal(stm32_can_state(), STM32_CAN_ACTIVE);
}

/* ---- transmit ---- */

static void test_can_tx_mailbox_contents(void **state)
{
    (void)state;
    assert_true(stm32_can_init());
    /* RPDO1 of node 1: controlword 0x000F, target velocity 5000 = 0x1388 */
    const uint8_t rpdo[6] = {0x0F, 0x00, 0x88, 0x13, 0x00, 0x00};
    co_frame_t f = frame(0x201, 6, rpdo);
    assert_int_equal(stm32_can_tx(&f), STM32_CAN_TX_OK);
    stm32_can_tx_isr(); /* the fake completes at once; the interrupt follows */
    /* SDO download 0x1017 = 100 ms to node 1 */
    const uint8_t sdo[8] = {0x2B, 0x17, 0x10, 0x00, 0x64, 0x00, 0x00, 0x00};
    f = frame(0x601, 8, sdo);
    assert_int_equal(stm32_can_tx(&f), STM32_CAN_TX_OK);
    stm32_can_tx_isr();
    f = frame(0x080, 0, NULL); /* SYNC */
    assert_int_equal(stm32_can_tx(&f), STM32_CAN_TX_OK);
    assert_int_equal(g_fake.can_tx_len, 3u);
    /* TIR = STID << 21 | TXRQ; TDTR = DLC; data little-endian */
    assert_int_equal(g_fake.can_tx[0].tir, 0x40200001u);
    assert_int_equal(g_fake.can_tx[0].tdtr, 6u);
    assert_int_equal(g_fake.can_tx[0].tdlr, 0x1388000Fu);
    assert_int_equal(g_fake.can_tx[0].tdhr, 0x00000000u);
    assert_int_equal(g_fake.can_tx[1].tir, 0xC0200001u);
    assert_int_equal(g_fake.can_tx[1].tdtr, 8u);
    assert_int_equal(g_fake.can_tx[1].tdlr, 0x0010172Bu);
    assert_int_equal(g_fake.can_tx[1].tdhr, 0x00000064u);
    assert_int_equal(g_fake.can_tx[2].tir, 0x10000001u);
    assert_int_equal(g_fake.can_tx[2].tdtr, 0u);
    /* completions counted by the TX interrupt, RQCP cleared */
    stm32_can_tx_isr();
    stm32_can_stats_t st;
    stm32_can_stats(&st);
    assert_int_equal(st.tx_frames, 3u);
    assert_int_equal(fake_peek(CAN_TSR(CAN1_BASE)) & 0x00010101u, 0u);
    /* out-of-range input is clamped: id to 11 bits, dlc to 8 */
    uint8_t nine[9] = {1, 2, 3, 4, 5, 6, 7, 8, 9};
    f = frame(0x7FF, 8, nine);
    f.id = 0xFFFF;
    f.dlc = 12;
    assert_int_equal(stm32_can_tx(&f), STM32_CAN_TX_OK);
    assert_int_equal(g_fake.can_tx[3].tir, 0xFFE00001u);
    assert_int_equal(g_fake.can_tx[3].tdtr, 8u);
    assert_int_equal(g_fake.can_tx[3].tdhr, 0x08070605u);
}

static void test_can_tx_backpressure(void **state)
{
    (void)state;
    assert_true(stm32_can_init());
    g_fake.can_tx_hold = true; /* no ACK: mailboxes stay pending */
    co_frame_t f;
    /* 3 mailboxes + 16 ring slots take 19 frames; the 20th is refused */
    for (unsigned i = 0; i < 19u; i++) {
        uint8_t d[1] = {(uint8_t)i};
        f = frame((uint16_t)(0x100u + i), 1, d);
        assert_int_equal(stm32_can_tx(&f), STM32_CAN_TX_OK);
    }
    uint8_t d20[1] = {19};
    f = frame(0x113, 1, d20);
    assert_int_equal(stm32_can_tx(&f), STM32_CAN_TX_FULL);
    assert_int_equal(stm32_can_send(0x114, 0, 0, 0), STM32_CAN_TX_FULL);
    assert_int_equal(g_fake.can_tx_len, 3u);
    assert_int_equal(stm32_can_tx_pending(), 16u);
    /* the bus takes them: each TX interrupt counts the completed mailboxes
     * and refills them, 3 per round: the 16 in 6 rounds, the 7th completes
     * the last one */
    for (unsigned round = 0; round < 7u; round++) {
        fake_can_tx_release();
        stm32_can_tx_isr();
    }
    assert_int_equal(stm32_can_tx_pending(), 0u);
    assert_int_equal(g_fake.can_tx_len, 19u);
    for (unsigned i = 0; i < 19u; i++) { /* none lost, request order kept */
        assert_int_equal(g_fake.can_tx[i].tir, ((0x100u + i) << 21) | 1u);
        assert_int_equal(g_fake.can_tx[i].tdlr, i);
    }
    stm32_can_stats_t st;
    stm32_can_stats(&st);
    assert_int_equal(st.tx_frames, 19u);
    assert_int_equal(st.tx_dropped, 0u);
    /* the refused frame goes now */
    assert_int_equal(stm32_can_tx(&f), STM32_CAN_TX_OK);
    assert_int_equal(g_fake.can_tx[19].tir, (0x113u << 21) | 1u);
}

/* Frames by value (the CANopen master's path): straight into an empty
 * mailbox while nothing waits, else behind the waiting ones; id masked,
 * DLC clamped whatever the caller passed. */
static void test_can_send_by_value(void **state)
{
    (void)state;
    assert_true(stm32_can_init());
    g_fake.can_tx_hold = true; /* no ACK: mailboxes stay pending */
    /* RPDO1 of node 2: controlword 0x0006, target velocity -2 = 0xFFFFFFFE:
     * bytes 06 00 FE FF FF FF */
    assert_int_equal(stm32_can_send(0x202, 6, 0xFFFE0006u, 0x0000FFFFu), STM32_CAN_TX_OK);
    assert_int_equal(g_fake.can_tx_len, 1u);
    assert_int_equal(stm32_can_tx_pending(), 0u); /* not through the ring */
    assert_int_equal(g_fake.can_tx[0].tir, (0x202u << 21) | 1u);
    assert_int_equal(g_fake.can_tx[0].tdtr, 6u);
    assert_int_equal(g_fake.can_tx[0].tdlr, 0xFFFE0006u);
    assert_int_equal(g_fake.can_tx[0].tdhr, 0x0000FFFFu);
    /* garbage id / DLC leave as 11 bits / 8 */
    assert_int_equal(stm32_can_send(0xF801, 15, 0x01020304u, 0xA5A5A5A5u), STM32_CAN_TX_OK);
    assert_int_equal(g_fake.can_tx[1].tir, (0x001u << 21) | 1u);
    assert_int_equal(g_fake.can_tx[1].tdtr, 8u);
    assert_int_equal(g_fake.can_tx[1].tdhr, 0xA5A5A5A5u);
    /* third mailbox, then the ring */
    assert_int_equal(stm32_can_send(0x080, 0, 0, 0), STM32_CAN_TX_OK);
    assert_int_equal(stm32_can_send(0x77F, 1, 0x05u, 0), STM32_CAN_TX_OK);
    assert_int_equal(g_fake.can_tx_len, 3u);
    assert_int_equal(stm32_can_tx_pending(), 1u);
    /* the mailboxes complete, the TX interrupt has not run yet: a new frame
     * must not overtake the one waiting in the ring */
    fake_can_tx_release();
    assert_int_equal(stm32_can_send(0x181, 0, 0, 0), STM32_CAN_TX_OK);
    assert_int_equal(stm32_can_tx_pending(), 0u);
    assert_int_equal(g_fake.can_tx_len, 5u);
    assert_int_equal(g_fake.can_tx[3].tir, (0x77Fu << 21) | 1u);
    assert_int_equal(g_fake.can_tx[3].tdtr, 1u);
    assert_int_equal(g_fake.can_tx[3].tdlr, 0x05u);
    assert_int_equal(g_fake.can_tx[4].tir, (0x181u << 21) | 1u);
    /* bus-off: dropped and counted, nothing written */
    g_fake.can_bus_off = true;
    assert_int_equal(stm32_can_send(0x080, 0, 0, 0), STM32_CAN_TX_DOWN);
    assert_int_equal(g_fake.can_tx_len, 5u);
    assert_int_equal(stm32_can_tx_pending(), 0u);
    stm32_can_stats_t st;
    stm32_can_stats(&st);
    assert_int_equal(st.tx_dropped, 1u);
}

/* ---- receive ---- */

static void test_can_rx_decode(void **state)
{
    (void)state;
    assert_true(stm32_can_init());
    /* TPDO1 of node 1: statusword 0x0237, position 10000 = 0x2710 */
    const uint8_t tpdo[6] = {0x37, 0x02, 0x10, 0x27, 0x00, 0x00};
    fake_can_rx(0x181, 6, tpdo);
    fake_can_rx(0x701, 1, (const uint8_t[]){0x05});
    assert_int_equal(fake_can_fifo0_level(), 2u);
    stm32_can_rx0_isr();
    assert_int_equal(fake_can_fifo0_level(), 0u); /* released with RFOM0 */
    co_frame_t r;
    assert_true(stm32_can_rx(&r));
    assert_int_equal(r.id, 0x181u);
    assert_int_equal(r.dlc, 6u);
    assert_memory_equal(r.data, tpdo, 6);
    assert_true(stm32_can_rx(&r));
    assert_int_equal(r.id, 0x701u);
    assert_int_equal(r.dlc, 1u);
    assert_int_equal(r.data[0], 0x05u);
    assert_false(stm32_can_rx(&r));
    /* raw registers: STID 0x585 in RIR bits 31:21, DLC 8, bytes LE */
    fake_can_rx_raw(0x585u << 21, 8u | (0u << 8), 0x00101743u, 0x00000064u);
    /* extended (IDE) and remote (RTR) frames are dropped and counted */
    fake_can_rx_raw((0x123u << 21) | 0x4u, 8u, 0, 0);
    fake_can_rx_raw((0x181u << 21) | 0x2u, 0u, 0, 0);
    stm32_can_rx0_isr();
    assert_true(stm32_can_rx(&r));
    assert_int_equal(r.id, 0x585u);
    const uint8_t sdo[8] = {0x43, 0x17, 0x10, 0x00, 0x64, 0x00, 0x00, 0x00};
    assert_memory_equal(r.data, sdo, 8);
    assert_false(stm32_can_rx(&r));
    stm32_can_stats_t st;
    stm32_can_stats(&st);
    assert_int_equal(st.rx_frames, 3u);
    assert_int_equal(st.rx_ignored, 2u);
    assert_int_equal(st.rx_overruns, 0u);
}

/* Received frames read where they lie in the ring (the master's path). */
static void test_can_rx_in_place(void **state)
{
    (void)state;
    assert_true(stm32_can_init());
    assert_int_equal(stm32_can_rx_pending(), 0u);
    assert_int_equal(stm32_can_rx_free(1u), 0u); /* nothing to free: no effect */
    assert_int_equal(stm32_can_rx_pending(), 0u);
    /* TPDO2 of node 2: velocity actual -1000 = 0xFFFFFC18 */
    fake_can_rx(0x282, 4, (const uint8_t[]){0x18, 0xFC, 0xFF, 0xFF});
    fake_can_rx(0x702, 1, (const uint8_t[]){0x7F});
    stm32_can_rx0_isr();
    assert_int_equal(stm32_can_rx_pending(), 2u);
    const co_frame_t *f = stm32_can_rx_at(0u);
    assert_int_equal(f->id, 0x282u);
    assert_int_equal(f->dlc, 4u);
    assert_memory_equal(f->data, ((const uint8_t[]){0x18, 0xFC, 0xFF, 0xFF}), 4);
    const co_frame_t *g = stm32_can_rx_at(1u);
    assert_int_equal(g->id, 0x702u);
    assert_int_equal(g->dlc, 1u);
    assert_int_equal(g->data[0], 0x7Fu);
    assert_int_equal(stm32_can_rx_free(1u), 1u); /* one left */
    assert_int_equal(stm32_can_rx_pending(), 1u);
    assert_ptr_equal(stm32_can_rx_at(0u), g); /* in place: not moved */
    assert_int_equal(stm32_can_rx_free(5u), 0u); /* at most the pending ones */
    assert_int_equal(stm32_can_rx_pending(), 0u);
    /* raw DLC 12 reads as 8 bytes */
    fake_can_rx_raw(0x181u << 21, 12u, 0x04030201u, 0x08070605u);
    stm32_can_rx0_isr();
    assert_int_equal(stm32_can_rx_pending(), 1u);
    f = stm32_can_rx_at(0u);
    assert_int_equal(f->id, 0x181u);
    assert_int_equal(f->dlc, 8u);
    assert_memory_equal(f->data, ((const uint8_t[]){1, 2, 3, 4, 5, 6, 7, 8}), 8);
    /* runs: 3 frames taken so far; 11 more bring the ring's tail to slot
     * 14, then 4 frames lie in slots 14, 15, 0, 1: two runs of 2 */
    assert_int_equal(stm32_can_rx_free(1u), 0u);
    for (unsigned i = 0; i < 11u; i++) {
        fake_can_rx((uint16_t)(0x300u + i), 0, NULL);
        stm32_can_rx0_isr();
    }
    assert_int_equal(stm32_can_rx_free(11u), 0u);
    for (unsigned i = 0; i < 4u; i++) {
        fake_can_rx((uint16_t)(0x400u + i), 1, (const uint8_t[]){(uint8_t)i});
        stm32_can_rx0_isr();
    }
    const co_frame_t *run = NULL;
    assert_int_equal(stm32_can_rx_run(&run), 2u);
    assert_int_equal(run[0].id, 0x400u);
    assert_int_equal(run[1].id, 0x401u);
    assert_int_equal(run[1].data[0], 1u);
    assert_int_equal(stm32_can_rx_free(2u), 2u);
    assert_int_equal(stm32_can_rx_run(&run), 2u);
    assert_int_equal(run[0].id, 0x402u);
    assert_int_equal(run[1].id, 0x403u);
    assert_int_equal(stm32_can_rx_free(2u), 0u);
    assert_int_equal(stm32_can_rx_run(&run), 0u);
}

static void test_can_rx_overruns(void **state)
{
    (void)state;
    assert_true(stm32_can_init());
    /* a 4th frame before the ISR ran: FOVR0, counted once */
    for (unsigned i = 0; i < 4u; i++) {
        fake_can_rx((uint16_t)(0x181u + i), 0, NULL);
    }
    assert_int_equal(g_fake.can_rx_lost, 1u);
    stm32_can_rx0_isr();
    stm32_can_stats_t st;
    stm32_can_stats(&st);
    assert_int_equal(st.rx_overruns, 1u);
    assert_int_equal(st.rx_frames, 3u);
    assert_int_equal(fake_peek(CAN_RF0R(CAN1_BASE)) & (CAN_RF0R_FOVR0 | CAN_RF0R_FULL0), 0u);
    /* ring of 16: 13 more fit (16 in all), the rest is counted */
    for (unsigned i = 0; i < 18u; i++) {
        fake_can_rx((uint16_t)(0x200u + i), 0, NULL);
        stm32_can_rx0_isr();
    }
    stm32_can_stats(&st);
    assert_int_equal(st.rx_frames, 16u);
    assert_int_equal(st.rx_overruns, 1u + 5u);
    co_frame_t r;
    unsigned n = 0;
    while (stm32_can_rx(&r)) {
        n++;
    }
    assert_int_equal(n, 16u);
    assert_int_equal(r.id, 0x20Cu); /* the last one kept: 0x200 + 12 */
}

/* ---- bus-off ---- */

static void test_can_bus_off(void **state)
{
    (void)state;
    assert_true(stm32_can_init());
    g_fake.can_bus_off = true;
    assert_int_equal(stm32_can_state(), STM32_CAN_BUS_OFF);
    assert_false(stm32_can_usable());
    stm32_can_service();
    stm32_can_service(); /* one entry, counted once */
    stm32_can_stats_t st;
    stm32_can_stats(&st);
    assert_int_equal(st.bus_off_count, 1u);
    assert_int_equal(st.tec, 255u);
    co_frame_t f = frame(0x080, 0, NULL);
    assert_int_equal(stm32_can_tx(&f), STM32_CAN_TX_DOWN);
    /* ABOM brought it back */
    g_fake.can_bus_off = false;
    stm32_can_service();
    assert_int_equal(stm32_can_state(), STM32_CAN_ACTIVE);
    assert_int_equal(stm32_can_tx(&f), STM32_CAN_TX_OK);
    g_fake.can_bus_off = true;
    stm32_can_service();
    stm32_can_stats(&st);
    assert_int_equal(st.bus_off_count, 2u);
    assert_int_equal(st.tx_dropped, 1u);
}

/* ---- fault path ---- */

static void test_can_motors_safe_quick_stop(void **state)
{
    (void)state;
    assert_true(stm32_can_init());
    g_fake.can_tx_hold = true;
    co_frame_t f;
    for (unsigned i = 0; i < 5u; i++) { /* old set-points waiting */
        f = frame((uint16_t)(0x201u + (i & 1u)), 0, NULL);
        assert_int_equal(stm32_can_tx(&f), STM32_CAN_TX_OK);
    }
    size_t before = g_fake.can_tx_len;
    assert_int_equal(before, 3u);
    stm32_motors_safe();
    assert_int_equal(g_fake.can_aborts, 3u); /* all three pending aborted */
    assert_int_equal(g_fake.can_tx_len, before + 2u);
    /* RPDO1 node 1 (0x201) and node 2 (0x202): controlword 0x0002, velocity 0 */
    assert_int_equal(g_fake.can_tx[before].tir, 0x40200001u);
    assert_int_equal(g_fake.can_tx[before].tdtr, 6u);
    assert_int_equal(g_fake.can_tx[before].tdlr, 0x00000002u);
    assert_int_equal(g_fake.can_tx[before].tdhr, 0u);
    assert_int_equal(g_fake.can_tx[before + 1u].tir, 0x40400001u);
    assert_int_equal(g_fake.can_tx[before + 1u].tdlr, 0x00000002u);
}

/* motor_can.c's constant master configuration is co_master_cfg_default()
 * for two single-axis drives with the board's node ids. */
static void test_can_master_cfg_is_default(void **state)
{
    (void)state;
    stm32_motor_init();
    co_master_cfg_t c;
    co_master_cfg_default(&c);
    c.nodes = 2;
    c.node[0].node_id = BOARD_CAN_NODE_L;
    c.node[1].node_id = BOARD_CAN_NODE_R;
    c.node[0].axes = 1;
    c.node[1].axes = 1;
    static co_master_t m;
    co_master_init(&m, &c);
    const co_master_cfg_t *a = &stm32_can_master()->cfg;
    const co_master_cfg_t *b = &m.cfg;
    assert_int_equal(a->nodes, b->nodes);
    for (unsigned i = 0; i < CO_MAX_NODES; i++) {
        assert_int_equal(a->node[i].node_id, b->node[i].node_id);
        assert_int_equal(a->node[i].axes, b->node[i].axes);
        assert_int_equal(a->node[i].axis_offset, b->node[i].axis_offset);
    }
    assert_int_equal(a->master_id, b->master_id);
    assert_int_equal(a->hb_producer_ms, b->hb_producer_ms);
    assert_int_equal(a->hb_consumer_ms, b->hb_consumer_ms);
    assert_int_equal(a->master_hb_ms, b->master_hb_ms);
    assert_int_equal(a->drive_consumer_ms, b->drive_consumer_ms);
    assert_int_equal(a->sdo_timeout_ms, b->sdo_timeout_ms);
    assert_int_equal(a->sdo_retries, b->sdo_retries);
    assert_int_equal(a->boot_wait_ms, b->boot_wait_ms);
    assert_int_equal(a->retry_ms, b->retry_ms);
    assert_int_equal(a->fault_reset_ms, b->fault_reset_ms);
    assert_int_equal(a->reset_on_start, b->reset_on_start);
    assert_int_equal(a->sync, b->sync);
    assert_memory_equal(stm32_can_master()->rx_node_id, m.rx_node_id, sizeof(m.rx_node_id));
}

static void test_can_motors_safe_without_controller(void **state)
{
    (void)state;
    stm32_motors_safe(); /* no clock to bxCAN: no register access but the checks */
    assert_int_equal(g_fake.can_tx_len, 0u);
    g_fake.can_inak_stuck = true;
    assert_false(stm32_can_init());
    stm32_motors_safe();
    assert_int_equal(g_fake.can_tx_len, 0u);
}

/* ---- end to end: motor_can + canopen over the fake ---- */

/* A drive's SDO server: keeps what is downloaded and answers uploads from
 * it (0x6061 mode display mirrors 0x6060), as a CiA 402 drive would. */
typedef struct {
    uint16_t index;
    uint8_t sub;
    uint32_t value;
} od_entry_t;

typedef struct {
    od_entry_t od[2][64];
    unsigned n[2];
    unsigned sdo_requests[2];
    unsigned nmt_start[2];
    size_t seen; /* g_fake.can_tx entries handled */
    bool started[2];
} drives_t;

static uint32_t frame_byte(const fake_can_tx_t *t, unsigned i)
{
    return ((i < 4u ? t->tdlr : t->tdhr) >> (8u * (i & 3u))) & 0xFFu;
}

static void od_store(drives_t *d, unsigned node, uint16_t index, uint8_t sub, uint32_t v)
{
    for (unsigned i = 0; i < d->n[node]; i++) {
        if (d->od[node][i].index == index && d->od[node][i].sub == sub) {
            d->od[node][i].value = v;
            return;
        }
    }
    assert_true(d->n[node] < 64u);
    d->od[node][d->n[node]++] = (od_entry_t){index, sub, v};
}

static uint32_t od_load(const drives_t *d, unsigned node, uint16_t index, uint8_t sub)
{
    if (index == 0x6061u) {
        index = 0x6060u;
    }
    for (unsigned i = 0; i < d->n[node]; i++) {
        if (d->od[node][i].index == index && d->od[node][i].sub == sub) {
            return d->od[node][i].value;
        }
    }
    return 0xDEADu;
}

/* Answers the frames the firmware sent since the last call. */
static void drives_answer(drives_t *d)
{
    for (; d->seen < g_fake.can_tx_len; d->seen++) {
        const fake_can_tx_t *t = &g_fake.can_tx[d->seen];
        uint32_t id = t->tir >> 21;
        if (id == 0x000u && frame_byte(t, 0) == 0x01u) { /* NMT start */
            unsigned node = frame_byte(t, 1) - 1u;
            assert_true(node < 2u);
            d->nmt_start[node]++;
            d->started[node] = true;
            continue;
        }
        if (id != 0x601u && id != 0x602u) {
            continue;
        }
        unsigned node = id - 0x601u;
        d->sdo_requests[node]++;
        uint8_t cmd = (uint8_t)frame_byte(t, 0);
        uint16_t index = (uint16_t)(frame_byte(t, 1) | frame_byte(t, 2) << 8);
        uint8_t sub = (uint8_t)frame_byte(t, 3);
        uint8_t a[8] = {0x60, (uint8_t)index, (uint8_t)(index >> 8), sub, 0, 0, 0, 0};
        if (cmd == 0x40u) { /* upload: expedited, 4 bytes given */
            uint32_t v = od_load(d, node, index, sub);
            a[0] = 0x43;
            a[4] = (uint8_t)v;
            a[5] = (uint8_t)(v >> 8);
            a[6] = (uint8_t)(v >> 16);
            a[7] = (uint8_t)(v >> 24);
        } else { /* expedited download, size in bits 3:2 */
            unsigned size = 4u - ((cmd >> 2) & 3u);
            uint32_t v = 0;
            for (unsigned i = 0; i < size; i++) {
                v |= frame_byte(t, 4u + i) << (8u * i);
            }
            od_store(d, node, index, sub, v);
        }
        fake_can_rx((uint16_t)(0x581u + node), 8, a);
        stm32_can_rx0_isr();
    }
}

/* The last frame with id since entry `from`, or NULL. */
static const fake_can_tx_t *last_with_id(size_t from, uint32_t id)
{
    const fake_can_tx_t *hit = NULL;
    for (size_t i = from; i < g_fake.can_tx_len; i++) {
        if ((g_fake.can_tx[i].tir >> 21) == id) {
            hit = &g_fake.can_tx[i];
        }
    }
    return hit;
}

static void tick_with_drives(drives_t *d, int32_t pos_l, int32_t pos_r)
{
    for (unsigned n = 0; n < 2u; n++) {
        if (d->started[n]) {
            fake_can_rx((uint16_t)(0x701u + n), 1, (const uint8_t[]){0x05});
            int32_t p = n == 0u ? pos_l : pos_r;
            uint32_t u = (uint32_t)p;
            const uint8_t tpdo[6] = {0x37, 0x02, (uint8_t)u, (uint8_t)(u >> 8), (uint8_t)(u >> 16),
                                     (uint8_t)(u >> 24)}; /* operation enabled */
            fake_can_rx((uint16_t)(0x181u + n), 6, tpdo);
            stm32_can_rx0_isr();
        }
    }
    advance_ms(10);
    hal_drive_enable(true);
    drives_answer(d);
}

static void test_can_drives_end_to_end(void **state)
{
    (void)state;
    static drives_t d;
    memset(&d, 0, sizeof(d));
    stm32_motor_init();
    /* NMT reset node 1 and node 2: id 0, [0x81, node] */
    assert_int_equal(g_fake.can_tx_len, 2u);
    assert_int_equal(g_fake.can_tx[0].tir, 0x00000001u);
    assert_int_equal(g_fake.can_tx[0].tdtr, 2u);
    assert_int_equal(g_fake.can_tx[0].tdlr, 0x00000181u);
    assert_int_equal(g_fake.can_tx[1].tdlr, 0x00000281u);
    hal_drive_status_t st;
    hal_drive_status(HAL_WHEEL_LEFT, &st);
    assert_false(st.online);
    d.seen = 2;

    /* boot-up of both drives: pre-operational, then the first SDO each */
    fake_can_rx(0x701, 1, (const uint8_t[]){0x00});
    fake_can_rx(0x702, 1, (const uint8_t[]){0x00});
    stm32_can_rx0_isr();
    advance_ms(10);
    hal_drive_set_speed(HAL_WHEEL_LEFT, 0);
    hal_drive_set_speed(HAL_WHEEL_RIGHT, 0);
    hal_drive_enable(false);
    /* NMT pre-op node 1, SDO 0x1017 = 100 to node 1, same for node 2 */
    assert_int_equal(g_fake.can_tx[2].tir, 0x00000001u);
    assert_int_equal(g_fake.can_tx[2].tdlr, 0x00000180u);
    assert_int_equal(g_fake.can_tx[3].tir, 0xC0200001u);
    assert_int_equal(g_fake.can_tx[3].tdlr, 0x0010172Bu);
    assert_int_equal(g_fake.can_tx[3].tdhr, 0x00000064u);
    assert_int_equal(g_fake.can_tx[4].tdlr, 0x00000280u);
    assert_int_equal(g_fake.can_tx[5].tir, 0xC0400001u);
    drives_answer(&d);

    /* the configuration runs to NMT start: 32 SDO transfers per drive */
    for (unsigned i = 0; i < 60u && (d.nmt_start[0] == 0u || d.nmt_start[1] == 0u); i++) {
        tick_with_drives(&d, 0, 0);
    }
    assert_int_equal(d.nmt_start[0], 1u);
    assert_int_equal(d.nmt_start[1], 1u);
    assert_int_equal(d.sdo_requests[0], 32u);
    assert_int_equal(d.sdo_requests[1], 32u);
    assert_int_equal(od_load(&d, 0, 0x1400u, 1u), 0x201u); /* RPDO1 COB-ID enabled */
    assert_int_equal(od_load(&d, 1, 0x1800u, 1u), 0x182u); /* TPDO1 COB-ID of node 2 */

    /* operational: 1000 mm/s left, -500 mm/s right */
    hal_drive_set_speed(HAL_WHEEL_LEFT, 1000 * 65536);
    hal_drive_set_speed(HAL_WHEEL_RIGHT, -500 * 65536);
    size_t from = g_fake.can_tx_len;
    tick_with_drives(&d, 123456, -5);
    /* 1000 mm/s * 4096 / 641.001 mm = 6390.006 -> 6390 = 0x18F6;
     * -500 mm/s -> -3195.003 -> -3195 = 0xFFFFF385; controlword 0x000F */
    const fake_can_tx_t *l = last_with_id(from, 0x201u);
    const fake_can_tx_t *r = last_with_id(from, 0x202u);
    assert_non_null(l);
    assert_non_null(r);
    assert_int_equal(l->tdtr, 6u);
    assert_int_equal(l->tdlr, 0x18F6000Fu);
    assert_int_equal(l->tdhr, 0x00000000u);
    assert_int_equal(r->tdlr, 0xF385000Fu);
    assert_int_equal(r->tdhr, 0x0000FFFFu);
    /* SYNC after the two RPDOs */
    const fake_can_tx_t *s = last_with_id(from, 0x080u);
    assert_non_null(s);
    assert_true(s > l && s > r);
    assert_int_equal(s->tdtr, 0u);
    /* TPDO position -> encoder count */
    assert_int_equal(hal_encoder_count(HAL_WHEEL_LEFT), 123456u);
    assert_int_equal(hal_encoder_count(HAL_WHEEL_RIGHT), 0xFFFFFFFBu);
    hal_drive_status(HAL_WHEEL_LEFT, &st);
    assert_true(st.online);
    assert_false(st.fault);
    assert_true(st.current);
    hal_drive_status(HAL_WHEEL_RIGHT, &st);
    assert_true(st.online);

    /* Between ticks the loop's passes take the drives' answers
     * (hal_drive_poll): the new positions read before the next tick, and
     * nothing is sent by a pass. */
    from = g_fake.can_tx_len;
    const uint8_t tp_l[6] = {0x37, 0x02, 0x80, 0xE2, 0x01, 0x00}; /* 123,456 + 64 = 0x1E280 */
    const uint8_t tp_r[6] = {0x37, 0x02, 0x05, 0x00, 0x00, 0x00}; /* 5 */
    fake_can_rx(0x181, 6, tp_l);
    fake_can_rx(0x182, 6, tp_r);
    stm32_can_rx0_isr();
    assert_int_equal(hal_encoder_count(HAL_WHEEL_LEFT), 123456u); /* not yet taken */
    hal_drive_poll(hal_time_ms());
    assert_int_equal(hal_encoder_count(HAL_WHEEL_LEFT), 123520u);
    assert_int_equal(hal_encoder_count(HAL_WHEEL_RIGHT), 5u);
    assert_int_equal(stm32_can_rx_pending(), 0u);
    hal_drive_poll(hal_time_ms()); /* nothing pending: nothing happens */
    assert_int_equal(g_fake.can_tx_len, from);

    /* disable: quick stop controlword 0x0002 and velocity 0 (MS-8: still sent) */
    from = g_fake.can_tx_len;
    fake_can_rx(0x701, 1, (const uint8_t[]){0x05});
    stm32_can_rx0_isr();
    advance_ms(10);
    hal_drive_enable(false);
    l = last_with_id(from, 0x201u);
    assert_non_null(l);
    assert_int_equal(l->tdlr, 0x00000002u);
    assert_int_equal(l->tdhr, 0u);

    /* bus-off: both drives read offline at once */
    g_fake.can_bus_off = true;
    hal_drive_status(HAL_WHEEL_LEFT, &st);
    assert_false(st.online);
    hal_drive_status(HAL_WHEEL_RIGHT, &st);
    assert_false(st.online);
    assert_int_equal(stm32_can_master_dropped(), 0u);
    hal_drive_enable(false);
    assert_true(stm32_can_master_dropped() > 0u);
}

static void test_can_drives_emcy_fault(void **state)
{
    (void)state;
    static drives_t d;
    memset(&d, 0, sizeof(d));
    stm32_motor_init();
    d.seen = g_fake.can_tx_len;
    fake_can_rx(0x701, 1, (const uint8_t[]){0x00});
    fake_can_rx(0x702, 1, (const uint8_t[]){0x00});
    stm32_can_rx0_isr();
    advance_ms(10);
    hal_drive_enable(false);
    drives_answer(&d);
    for (unsigned i = 0; i < 60u && (d.nmt_start[0] == 0u || d.nmt_start[1] == 0u); i++) {
        tick_with_drives(&d, 0, 0);
    }
    tick_with_drives(&d, 0, 0);
    hal_drive_status_t st;
    hal_drive_status(HAL_WHEEL_RIGHT, &st);
    assert_true(st.online);
    assert_false(st.fault);
    /* EMCY 0x082: error code 0x2310 (continuous over-current), register 0x03 */
    fake_can_rx(0x082, 8, (const uint8_t[8]){0x10, 0x23, 0x03, 0, 0, 0, 0, 0});
    stm32_can_rx0_isr();
    tick_with_drives(&d, 0, 0);
    hal_drive_status(HAL_WHEEL_RIGHT, &st);
    assert_true(st.fault);
    hal_drive_status(HAL_WHEEL_LEFT, &st);
    assert_false(st.fault);
    assert_int_equal(stm32_can_master()->node[1].emcy_code, 0x2310u);
    /* heartbeat loss: no frames from the drives for > 200 ms -> offline */
    for (unsigned i = 0; i < 21u; i++) {
        advance_ms(10);
        hal_drive_enable(false);
    }
    hal_drive_status(HAL_WHEEL_LEFT, &st);
    assert_false(st.online);
    assert_int_equal(stm32_can_master()->node[0].hb_lost, 1u);
}

/* The bus held up (no ACK) from the start: NMT reset 1 and 2 take
 * mailboxes 0 and 1; both drives boot; the first tick sends pre-op 1
 * (mailbox 2), then SDO 1, pre-op 2, SDO 2 and the heartbeat into the ring. */
static void boot_two_drives_bus_held(void)
{
    g_fake.can_tx_hold = true;
    stm32_motor_init();
    fake_can_rx(0x701, 1, (const uint8_t[]){0x00});
    fake_can_rx(0x702, 1, (const uint8_t[]){0x00});
    stm32_can_rx0_isr();
    advance_ms(10);
    hal_drive_enable(false);
}

/* Mailboxes busy (no ACK): the master's frames back up into the driver's
 * ring; none is lost and the bus order is the order they were made in. */
static void test_can_drives_backpressure_order(void **state)
{
    (void)state;
    boot_two_drives_bus_held();
    assert_int_equal(g_fake.can_tx_len, 3u);
    assert_int_equal(stm32_can_tx_pending(), 4u);
    /* node 1 acknowledges its first 10 downloads at once: 10 more SDOs,
     * 14 of 16 ring slots in use */
    static const uint16_t k_idx[11] = {0x1017, 0x1016, 0x1400, 0x1600, 0x1600, 0x1600,
                                       0x1600, 0x1400, 0x1400, 0x1800, 0x1A00};
    static const uint8_t k_sub[11] = {0, 1, 1, 0, 1, 2, 0, 2, 1, 1, 0};
    for (unsigned i = 0; i < 10u; i++) {
        const uint8_t ack[8] = {0x60, (uint8_t)k_idx[i], (uint8_t)(k_idx[i] >> 8), k_sub[i], 0, 0, 0, 0};
        fake_can_rx(0x581, 8, ack);
        stm32_can_rx0_isr();
    }
    advance_ms(1);
    hal_drive_enable(false);
    assert_int_equal(stm32_can_tx_pending(), 14u);
    assert_int_equal(stm32_can_master()->tx_overflow, 0u);
    /* the bus comes back: each TX interrupt moves 3 of the 14: 5 rounds */
    g_fake.can_tx_hold = false;
    for (unsigned k = 0; k < 5u; k++) {
        fake_can_tx_release();
        stm32_can_tx_isr();
        advance_ms(1);
        hal_drive_enable(false);
    }
    assert_int_equal(g_fake.can_tx_len, 17u);
    static const uint32_t k_ids[7] = {0x000, 0x000, 0x000, 0x601, 0x000, 0x602, 0x77F};
    for (unsigned i = 0; i < 7u; i++) {
        assert_int_equal(g_fake.can_tx[i].tir >> 21, k_ids[i]);
    }
    for (unsigned i = 1; i <= 10u; i++) {
        const fake_can_tx_t *t = &g_fake.can_tx[6u + i];
        assert_int_equal(t->tir >> 21, 0x601u);
        assert_int_equal((t->tdlr >> 8) & 0xFFFFu, k_idx[i]);
        assert_int_equal(t->tdlr >> 24, k_sub[i]);
    }
    assert_int_equal(stm32_can_master()->tx_overflow, 0u);
}

/* More frames than the 16 ring slots while the bus is held up: the
 * master's frame that finds the ring full is dropped and counted
 * (tx_overflow); the SDO it carried is sent again after the SDO timeout
 * (50 ms), so the configuration goes on. */
static void test_can_drives_tx_ring_full(void **state)
{
    (void)state;
    boot_two_drives_bus_held();
    assert_int_equal(stm32_can_tx_pending(), 4u);
    /* the first 14 steps of a node (canopen.h): 0x1017, 0x1016:1, RPDO1
     * (0x1400:1 off, 0x1600:0 = 0, :1, :2, 0x1600:0 = 2, 0x1400:2, 0x1400:1
     * on), TPDO1 (0x1800:1 off, 0x1A00:0 = 0, :1, :2, 0x1A00:0 = 2) */
    static const uint16_t k_idx[14] = {0x1017, 0x1016, 0x1400, 0x1600, 0x1600, 0x1600, 0x1600,
                                       0x1400, 0x1400, 0x1800, 0x1A00, 0x1A00, 0x1A00, 0x1A00};
    static const uint8_t k_sub[14] = {0, 1, 1, 0, 1, 2, 0, 2, 1, 1, 0, 1, 2, 0};
    /* 12 acknowledgements (steps 0..11): 12 more SDOs fill the ring (4 + 12 = 16) */
    for (unsigned i = 0; i < 13u; i++) {
        const uint8_t ack[8] = {0x60, (uint8_t)k_idx[i], (uint8_t)(k_idx[i] >> 8), k_sub[i], 0, 0, 0, 0};
        fake_can_rx(0x581, 8, ack);
        stm32_can_rx0_isr();
        if (i == 11u) {
            advance_ms(1);
            hal_drive_enable(false);
            assert_int_equal(stm32_can_tx_pending(), 16u);
            assert_int_equal(stm32_can_master()->tx_overflow, 0u);
        }
    }
    /* the 13th: the request for step 13 (0x1A00:0) finds no slot */
    advance_ms(1);
    hal_drive_enable(false);
    assert_int_equal(stm32_can_master()->tx_overflow, 1u);
    assert_int_equal(stm32_can_tx_pending(), 16u);
    /* the bus comes back: 3 + 16 frames on the bus, the last one step 12 */
    g_fake.can_tx_hold = false;
    for (unsigned k = 0; k < 6u; k++) {
        fake_can_tx_release();
        stm32_can_tx_isr();
    }
    assert_int_equal(g_fake.can_tx_len, 19u);
    const fake_can_tx_t *t = last_with_id(0, 0x601u);
    assert_non_null(t);
    /* download 4 bytes (0x23) to 0x1A00:2: map entry 0x6064, 32 bits */
    assert_int_equal(t->tdlr, 0x021A0023u);
    assert_int_equal(t->tdhr, 0x60640020u);
    size_t from = g_fake.can_tx_len;
    /* 50 ms after the lost request: the same request again */
    for (unsigned ms = 0; ms < 50u; ms++) {
        advance_ms(1);
        hal_drive_enable(false);
    }
    t = last_with_id(from, 0x601u);
    assert_non_null(t);
    assert_int_equal(t->tdlr, 0x001A002Fu); /* download 1 byte (0x2F): 0x1A00:0 = 2 */
    assert_int_equal(t->tdhr, 0x00000002u);
    assert_int_equal(stm32_can_master()->node[0].sdo_timeouts, 1u);
    assert_int_equal(stm32_can_master()->node[0].step, 13u);
}

static void test_can_drives_offline_when_controller_absent(void **state)
{
    (void)state;
    g_fake.can_inak_stuck = true; /* the QEMU case */
    stm32_motor_init();
    for (unsigned i = 0; i < 30u; i++) {
        advance_ms(10);
        hal_drive_set_speed(HAL_WHEEL_LEFT, 100 * 65536);
        hal_drive_enable(true);
    }
    hal_drive_status_t st;
    hal_drive_status(HAL_WHEEL_LEFT, &st);
    assert_false(st.online);
    assert_int_equal(hal_encoder_count(HAL_WHEEL_LEFT), 0u);
    assert_int_equal(g_fake.can_tx_len, 0u);
    assert_true(stm32_can_master_dropped() >= 2u); /* the NMT resets, heartbeats */
    assert_int_equal(stm32_can_master()->tx_overflow, 0u); /* dropped, not piled up */
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test_setup(test_can_btr, setup),
        cmocka_unit_test_setup(test_can_init_registers, setup),
        cmocka_unit_test_setup(test_can_init_no_inak_bounded, setup),
        cmocka_unit_test_setup(test_can_init_bus_dominant_syncing, setup),
        cmocka_unit_test_setup(test_can_tx_mailbox_contents, setup),
        cmocka_unit_test_setup(test_can_tx_backpressure, setup),
        cmocka_unit_test_setup(test_can_send_by_value, setup),
        cmocka_unit_test_setup(test_can_rx_decode, setup),
        cmocka_unit_test_setup(test_can_rx_in_place, setup),
        cmocka_unit_test_setup(test_can_rx_overruns, setup),
        cmocka_unit_test_setup(test_can_bus_off, setup),
        cmocka_unit_test_setup(test_can_motors_safe_quick_stop, setup),
        cmocka_unit_test_setup(test_can_master_cfg_is_default, setup),
        cmocka_unit_test_setup(test_can_motors_safe_without_controller, setup),
        cmocka_unit_test_setup(test_can_drives_end_to_end, setup),
        cmocka_unit_test_setup(test_can_drives_emcy_fault, setup),
        cmocka_unit_test_setup(test_can_drives_backpressure_order, setup),
        cmocka_unit_test_setup(test_can_drives_tx_ring_full, setup),
        cmocka_unit_test_setup(test_can_drives_offline_when_controller_absent, setup),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
