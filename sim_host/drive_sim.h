/* SPDX-License-Identifier: MIT */
/* The simulated CiA 402 drive (one or two axes), as a library: no OS, no
 * sockets. slambase-drive-sim (drive_sim_main.c) puts it on a SocketCAN
 * interface; tests/vm/can/unit_canopen.c runs it against the CANopen master
 * in simulated time.
 *   NMT slave (boot-up, pre-operational, operational, stopped, reset),
 *   heartbeat producer (0x1017) and consumer (0x1016: loss -> EMCY 0x8130
 *   and fault), expedited SDO server, 4 RPDOs / 4 TPDOs with run-time
 *   mapping (TPDOs on SYNC or event timer), the CiA 402 state machine in
 *   profile velocity mode (0x6060 = 3) with acceleration limits, position
 *   integrated from the velocity at 1 ms, EMCY on injected faults.
 * Axis 1 of a dual-channel drive uses the objects at +0x800 (0x68xx). */
#ifndef SIM_DRIVE_SIM_H
#define SIM_DRIVE_SIM_H

#include <stdbool.h>
#include <stdint.h>

#include "canopen.h"

#define DS_AXES 2u
#define DS_PDOS 4u
#define DS_MAP 4u
#define DS_AXIS_OFFSET 0x800u

typedef struct {
    uint32_t cob;      /* bit 31 = not valid */
    uint8_t ttype;
    uint16_t event_ms;
    uint8_t count;
    uint32_t map[DS_MAP];
    uint8_t sync_count;
    uint32_t last_ms;
} ds_pdo_t;

typedef struct {
    co402_state_t state;
    uint16_t cw;
    uint16_t prev_cw;
    int8_t mode;
    int32_t target;      /* 0x60FF, counts/s */
    int32_t vel;         /* 0x606C */
    uint32_t pos;        /* 0x6064 */
    int32_t pos_rem;     /* counts/1000 carried */
    uint32_t accel;      /* 0x6083, counts/s^2 */
    uint32_t qs_decel;   /* 0x6085 */
    int32_t vel_rem;     /* accel remainder, counts/s * 1000 */
    uint16_t error_code; /* 0x603F */
} ds_axis_t;

/* What the caller gives the drive: where its frames go and its log. */
typedef struct {
    void (*tx)(void *ctx, const co_frame_t *f);
    void *ctx;                                         /* for tx and log */
    void (*log)(void *ctx, const char *msg, int axis); /* axis -1 = node; NULL: quiet */
    bool verbose;                                      /* log the CiA 402 state changes too */
} ds_io_t;

typedef struct {
    ds_io_t io;
    uint8_t node_id;
    uint8_t axes;
    uint8_t nmt;         /* 0x7F pre-op, 0x05 operational, 0x04 stopped */
    uint16_t hb_ms;      /* 0x1017 */
    uint32_t hb_consumer;/* 0x1016:01 */
    uint32_t last_hb_tx;
    uint32_t last_master_hb;
    bool master_seen;
    uint8_t error_register;
    ds_pdo_t rpdo[DS_PDOS];
    ds_pdo_t tpdo[DS_PDOS];
    ds_axis_t ax[DS_AXES];
    bool fault_latched;  /* set by the caller: injected faults survive a fault reset */
    uint32_t now_ms;
    bool have_time;
    /* counters */
    uint32_t boots, sdo_requests, sdo_aborts, rpdos, syncs, emcys, hb_events, resets;
} ds_t;

/* Resets d and boots the drive (boot-up frame sent through io->tx); axes
 * is clamped to 1..DS_AXES. */
void ds_init(ds_t *d, const ds_io_t *io, uint8_t node_id, uint8_t axes, uint32_t now_ms);
/* One frame from the bus (NMT, SYNC, SDO, heartbeat, RPDO). */
void ds_rx(ds_t *d, const co_frame_t *f);
/* Runs the 1 ms ticks up to now_ms (at most 100 of them after a stall). */
void ds_step(ds_t *d, uint32_t now_ms);
/* A fault on axis (EMCY code, error register, FAULT_REACTION). */
void ds_inject_fault(ds_t *d, unsigned axis, uint16_t code);
/* A reset: boot-up again, the configuration forgotten. */
void ds_power_cycle(ds_t *d);

#endif
