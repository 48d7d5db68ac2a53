/* SPDX-License-Identifier: MIT */
/* The Core's events (SEND_EVENT, protocol.md §9.13; behaviour.md §9,
 * EV-1..EV-3): the state they set and their counters. Pure logic: time is
 * given; the motion reactions (MS-5, MS-6) go to the motion module. */
#ifndef SLAMBASE_EVENTS_H
#define SLAMBASE_EVENTS_H

#include "proto/msg.h"
#include "slambase/motion.h"

#define EVENTS_LIDAR_FAULT_SHOW_MS 10000u /* EV-2: the fault indication's time */

typedef struct {
    bool core_ready;         /* SYSTEM_UP_OK seen, no CORE_DISCONNECT since */
    bool sweep_on;           /* START_SWEEP / END_SWEEP */
    bool vacuum_on;          /* START_VACUUM / END_VACUUM */
    bool lidar_fault;        /* a LIDAR failure shown (fault LED) */
    uint32_t lidar_fault_ms; /* time of the last LIDAR failure */
    uint32_t seen;           /* every event received */
    uint32_t unknown;        /* events without a reaction */
} events_t;

/* Handles one event (EV-2), after its answer was queued (EV-1). Bounded,
 * never blocks. */
void events_handle(events_t *e, motion_t *m, uint8_t code, uint32_t now_ms);

/* Ends the LIDAR fault indication 10 s after the last failure (called by
 * the control tick). */
void events_tick(events_t *e, uint32_t now_ms);

#endif
