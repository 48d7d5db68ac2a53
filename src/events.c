/* SPDX-License-Identifier: MIT */
#include "slambase/events.h"

void events_handle(events_t *e, motion_t *m, uint8_t code, uint32_t now_ms)
{
    e->seen++;
    switch (code) {
    case MSG_EVENT_LIDAR_CONN_FAIL:
    case MSG_EVENT_LIDAR_RAMPUP_FAIL:
        e->lidar_fault = true;
        e->lidar_fault_ms = now_ms;
        break;
    case MSG_EVENT_SYSTEM_UP_OK:
        e->core_ready = true;
        motion_fw_update_end(m);
        break;
    case MSG_EVENT_FIRMWARE_UPDATE:
        motion_stop_event(m, true, now_ms); /* MS-6 */
        break;
    case MSG_EVENT_CORE_DISCONNECT:
        motion_stop_event(m, false, now_ms); /* MS-5 */
        e->core_ready = false;
        break;
    case MSG_EVENT_FIRMWARE_UPDATE_OK:
        motion_fw_update_end(m);
        break;
    case MSG_EVENT_START_SWEEP:
        e->sweep_on = true;
        break;
    case MSG_EVENT_END_SWEEP:
        e->sweep_on = false;
        break;
    case MSG_EVENT_START_VACUUM:
        e->vacuum_on = true;
        break;
    case MSG_EVENT_END_VACUUM:
        e->vacuum_on = false;
        break;
    default:
        e->unknown++; /* counted only (EV-2) */
        break;
    }
}

void events_tick(events_t *e, uint32_t now_ms)
{
    if (e->lidar_fault && sb_elapsed(now_ms, e->lidar_fault_ms, EVENTS_LIDAR_FAULT_SHOW_MS)) {
        e->lidar_fault = false;
    }
}
