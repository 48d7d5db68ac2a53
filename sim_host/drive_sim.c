/* SPDX-License-Identifier: MIT */
/* The simulated CiA 402 drive: see drive_sim.h. */
#include "drive_sim.h"

#include <string.h>

static void emit(ds_t *d, uint32_t id, const uint8_t *data, uint8_t dlc)
{
    co_frame_t f;
    memset(&f, 0, sizeof(f));
    f.id = (uint16_t)(id & 0x7FFu);
    f.dlc = dlc;
    if (dlc > 0u) {
        memcpy(f.data, data, dlc);
    }
    if (d->io.tx != NULL) {
        d->io.tx(d->io.ctx, &f);
    }
}

static void note(ds_t *d, const char *msg)
{
    if (d->io.log != NULL) {
        d->io.log(d->io.ctx, msg, -1);
    }
}

static void wr_le(uint8_t *p, uint32_t v, unsigned n)
{
    for (unsigned i = 0; i < n; i++) {
        p[i] = (uint8_t)(v >> (8u * i));
    }
}

static uint32_t rd_le(const uint8_t *p, unsigned n)
{
    uint32_t v = 0;
    for (unsigned i = 0; i < n; i++) {
        v |= (uint32_t)p[i] << (8u * i);
    }
    return v;
}

static uint16_t statusword(const ds_axis_t *a)
{
    uint16_t sw = 0x0200u; /* remote */
    switch (a->state) {
    case CO402_NOT_READY: sw |= 0x0000u; break;
    case CO402_SWITCH_ON_DISABLED: sw |= 0x0040u; break;
    case CO402_READY_TO_SWITCH_ON: sw |= 0x0031u; break;
    case CO402_SWITCHED_ON: sw |= 0x0033u; break;
    case CO402_OPERATION_ENABLED: sw |= 0x0037u; break;
    case CO402_QUICK_STOP_ACTIVE: sw |= 0x0017u; break;
    case CO402_FAULT_REACTION: sw |= 0x001Fu; break;
    case CO402_FAULT: sw |= 0x0018u; break;
    case CO402_UNKNOWN: break;
    }
    return sw;
}

static void send_emcy(ds_t *d, uint16_t code, uint8_t axis)
{
    uint8_t b[8] = {0};
    wr_le(b, code, 2);
    b[2] = d->error_register;
    b[3] = axis; /* manufacturer field: the axis */
    d->emcys++;
    emit(d, 0x080u + d->node_id, b, 8);
}

static void reset_comm(ds_t *d)
{
    d->hb_ms = 0;
    d->hb_consumer = 0;
    d->master_seen = false;
    for (unsigned p = 0; p < DS_PDOS; p++) {
        memset(&d->rpdo[p], 0, sizeof(d->rpdo[p]));
        memset(&d->tpdo[p], 0, sizeof(d->tpdo[p]));
        d->rpdo[p].cob = 0x80000000u | (0x200u + 0x100u * p + d->node_id);
        d->tpdo[p].cob = 0x80000000u | (0x180u + 0x100u * p + d->node_id);
        d->rpdo[p].ttype = 0xFFu;
        d->tpdo[p].ttype = 0xFFu;
    }
}

static void boot(ds_t *d)
{
    reset_comm(d);
    d->error_register = 0;
    for (unsigned a = 0; a < DS_AXES; a++) {
        ds_axis_t *x = &d->ax[a];
        uint32_t pos = x->pos; /* multi-turn absolute position survives a reset */
        memset(x, 0, sizeof(*x));
        x->pos = pos;
        x->state = CO402_SWITCH_ON_DISABLED; /* after NOT_READY's self test */
        x->accel = 100000u;
        x->qs_decel = 400000u;
    }
    d->nmt = 0x7Fu;
    d->boots++;
    uint8_t b[1] = {0x00};
    emit(d, 0x700u + d->node_id, b, 1); /* boot-up */
    note(d, "boot-up sent (configuration forgotten)");
}

void ds_init(ds_t *d, const ds_io_t *io, uint8_t node_id, uint8_t axes, uint32_t now_ms)
{
    memset(d, 0, sizeof(*d));
    d->io = *io;
    d->node_id = node_id;
    d->axes = axes < 1u ? 1u : (axes > DS_AXES ? DS_AXES : axes);
    d->now_ms = now_ms;
    d->have_time = true;
    d->last_hb_tx = now_ms;
    boot(d);
}

void ds_power_cycle(ds_t *d)
{
    d->resets++;
    boot(d);
}

/* ---- object dictionary ---- */

#define ABORT_NO_OBJECT 0x06020000u
#define ABORT_NO_SUB 0x06090011u
#define ABORT_READ_ONLY 0x06010002u
#define ABORT_LENGTH 0x06070010u
#define ABORT_RANGE 0x06090030u
#define ABORT_MAPPING 0x06040041u
#define ABORT_STATE 0x08000022u
#define ABORT_COMMAND 0x05040001u

/* Reads (write == false) or writes an object. size in/out in bytes. 0 or
 * an SDO abort code. */
static uint32_t od_access(ds_t *d, uint16_t idx, uint8_t sub, bool write, uint32_t *val,
                          uint8_t *size);

static bool mappable(ds_t *d, uint32_t entry)
{
    uint32_t v = 0;
    uint8_t sz = 0;
    uint16_t idx = (uint16_t)(entry >> 16);
    if (idx < 0x6000u) {
        return false;
    }
    if (od_access(d, idx, (uint8_t)(entry >> 8), false, &v, &sz) != 0u) {
        return false;
    }
    return (entry & 0xFFu) == 8u * sz;
}

static uint32_t pdo_access(ds_t *d, ds_pdo_t *p, bool tpdo, bool map, uint8_t sub, bool write,
                           uint32_t *val, uint8_t *size)
{
    if (map) {
        if (sub == 0u) {
            if (!write) {
                *val = p->count;
                *size = 1;
                return 0;
            }
            if (*val > DS_MAP) {
                return ABORT_RANGE;
            }
            unsigned bits = 0;
            for (unsigned i = 0; i < *val; i++) {
                bits += p->map[i] & 0xFFu;
            }
            if (bits > 64u) {
                return ABORT_MAPPING;
            }
            p->count = (uint8_t)*val;
            return 0;
        }
        if (sub > DS_MAP) {
            return ABORT_NO_SUB;
        }
        if (!write) {
            *val = p->map[sub - 1u];
            *size = 4;
            return 0;
        }
        if (p->count != 0u) {
            return ABORT_STATE; /* CiA 301: clear sub 0 before changing entries */
        }
        if (*size != 4u || !mappable(d, *val)) {
            return ABORT_MAPPING;
        }
        p->map[sub - 1u] = *val;
        return 0;
    }
    switch (sub) {
    case 0:
        if (write) {
            return ABORT_READ_ONLY;
        }
        *val = tpdo ? 5u : 2u;
        *size = 1;
        return 0;
    case 1:
        if (write) {
            p->cob = *val;
            p->sync_count = 0;
        } else {
            *val = p->cob;
            *size = 4;
        }
        return 0;
    case 2:
        if (write) {
            p->ttype = (uint8_t)*val;
        } else {
            *val = p->ttype;
            *size = 1;
        }
        return 0;
    case 5:
        if (!tpdo) {
            return ABORT_NO_SUB;
        }
        if (write) {
            p->event_ms = (uint16_t)*val;
        } else {
            *val = p->event_ms;
            *size = 2;
        }
        return 0;
    default:
        return ABORT_NO_SUB;
    }
}

static uint32_t axis_access(ds_t *d, ds_axis_t *x, uint16_t obj, uint8_t sub, bool write,
                            uint32_t *val, uint8_t *size)
{
    if (sub != 0u) {
        return ABORT_NO_SUB;
    }
    (void)d;
    switch (obj) {
    case 0x603F:
        if (write) return ABORT_READ_ONLY;
        *val = x->error_code; *size = 2; return 0;
    case 0x6040:
        if (write) { x->cw = (uint16_t)*val; } else { *val = x->cw; *size = 2; }
        return 0;
    case 0x6041:
        if (write) return ABORT_READ_ONLY;
        *val = statusword(x); *size = 2; return 0;
    case 0x6060:
        if (write) { x->mode = (int8_t)(uint8_t)*val; } else { *val = (uint8_t)x->mode; *size = 1; }
        return 0;
    case 0x6061:
        if (write) return ABORT_READ_ONLY;
        *val = (uint8_t)x->mode; *size = 1; return 0;
    case 0x6064:
        if (write) return ABORT_READ_ONLY;
        *val = x->pos; *size = 4; return 0;
    case 0x606C:
        if (write) return ABORT_READ_ONLY;
        *val = (uint32_t)x->vel; *size = 4; return 0;
    case 0x6083:
        if (write) { x->accel = *val; } else { *val = x->accel; *size = 4; }
        return 0;
    case 0x6085:
        if (write) { x->qs_decel = *val; } else { *val = x->qs_decel; *size = 4; }
        return 0;
    case 0x60FF:
        if (write) { x->target = (int32_t)*val; } else { *val = (uint32_t)x->target; *size = 4; }
        return 0;
    default:
        return ABORT_NO_OBJECT;
    }
}

static uint32_t od_access(ds_t *d, uint16_t idx, uint8_t sub, bool write, uint32_t *val,
                          uint8_t *size)
{
    if (idx >= 0x6000u && idx < 0x6000u + DS_AXIS_OFFSET * d->axes) {
        unsigned a = (idx - 0x6000u) / DS_AXIS_OFFSET;
        return axis_access(d, &d->ax[a], (uint16_t)(idx - a * DS_AXIS_OFFSET), sub, write, val,
                           size);
    }
    if (idx >= 0x1400u && idx < 0x1400u + DS_PDOS) {
        return pdo_access(d, &d->rpdo[idx - 0x1400u], false, false, sub, write, val, size);
    }
    if (idx >= 0x1600u && idx < 0x1600u + DS_PDOS) {
        return pdo_access(d, &d->rpdo[idx - 0x1600u], false, true, sub, write, val, size);
    }
    if (idx >= 0x1800u && idx < 0x1800u + DS_PDOS) {
        return pdo_access(d, &d->tpdo[idx - 0x1800u], true, false, sub, write, val, size);
    }
    if (idx >= 0x1A00u && idx < 0x1A00u + DS_PDOS) {
        return pdo_access(d, &d->tpdo[idx - 0x1A00u], true, true, sub, write, val, size);
    }
    switch (idx) {
    case 0x1000:
        if (sub != 0u) return ABORT_NO_SUB;
        if (write) return ABORT_READ_ONLY;
        *val = d->axes > 1u ? 0x02020192u : 0x00020192u; *size = 4; return 0;
    case 0x1001:
        if (sub != 0u) return ABORT_NO_SUB;
        if (write) return ABORT_READ_ONLY;
        *val = d->error_register; *size = 1; return 0;
    case 0x1016:
        if (sub == 0u) {
            if (write) return ABORT_READ_ONLY;
            *val = 1; *size = 1; return 0;
        }
        if (sub != 1u) return ABORT_NO_SUB;
        if (write) { d->hb_consumer = *val; d->master_seen = false; }
        else { *val = d->hb_consumer; *size = 4; }
        return 0;
    case 0x1017:
        if (sub != 0u) return ABORT_NO_SUB;
        if (write) { d->hb_ms = (uint16_t)*val; d->last_hb_tx = d->now_ms - d->hb_ms; }
        else { *val = d->hb_ms; *size = 2; }
        return 0;
    default:
        return ABORT_NO_OBJECT;
    }
}

static void sdo_reply(ds_t *d, const uint8_t *req, uint8_t cmd, uint32_t val)
{
    uint8_t b[8];
    b[0] = cmd;
    b[1] = req[1];
    b[2] = req[2];
    b[3] = req[3];
    wr_le(&b[4], val, 4);
    emit(d, 0x580u + d->node_id, b, 8);
}

static void sdo_server(ds_t *d, const co_frame_t *f)
{
    if (f->dlc != 8u || d->nmt == 0x04u) {
        return; /* no SDO in stopped */
    }
    d->sdo_requests++;
    const uint8_t *q = f->data;
    uint16_t idx = (uint16_t)rd_le(&q[1], 2);
    uint8_t sub = q[3];
    uint8_t ccs = (uint8_t)(q[0] >> 5);
    uint32_t abort = 0, val = 0;
    uint8_t size = 0;
    if (ccs == 1u && (q[0] & 0x02u) != 0u) { /* expedited download */
        size = (q[0] & 0x01u) != 0u ? (uint8_t)(4u - ((q[0] >> 2) & 3u)) : 4u;
        val = rd_le(&q[4], size);
        uint32_t cur = 0;
        uint8_t cur_size = 0;
        abort = od_access(d, idx, sub, false, &cur, &cur_size);
        if (abort == ABORT_READ_ONLY) {
            abort = 0; /* write-only objects do not exist here */
        }
        if (abort == 0u && cur_size != 0u && (q[0] & 0x01u) != 0u && cur_size != size) {
            abort = ABORT_LENGTH;
        }
        if (abort == 0u) {
            abort = od_access(d, idx, sub, true, &val, &size);
        }
        if (abort == 0u) {
            sdo_reply(d, q, 0x60u, 0);
            return;
        }
    } else if (ccs == 2u) { /* upload */
        abort = od_access(d, idx, sub, false, &val, &size);
        if (abort == 0u) {
            sdo_reply(d, q, (uint8_t)(0x43u | ((4u - size) << 2)), val);
            return;
        }
    } else if (ccs == 4u) {
        return; /* abort from the client */
    } else {
        abort = ABORT_COMMAND; /* segmented / block transfers not supported */
    }
    d->sdo_aborts++;
    sdo_reply(d, q, 0x80u, abort);
}

/* ---- NMT, PDO ---- */

static void nmt(ds_t *d, const co_frame_t *f)
{
    if (f->dlc != 2u || (f->data[1] != 0u && f->data[1] != d->node_id)) {
        return;
    }
    switch (f->data[0]) {
    case CO_NMT_START: d->nmt = 0x05u; note(d, "NMT operational"); break;
    case CO_NMT_STOP: d->nmt = 0x04u; note(d, "NMT stopped"); break;
    case CO_NMT_PREOP: d->nmt = 0x7Fu; note(d, "NMT pre-operational"); break;
    case CO_NMT_RESET_NODE:
    case CO_NMT_RESET_COMM:
        note(d, "NMT reset");
        ds_power_cycle(d);
        break;
    default: break;
    }
}

static void rpdo(ds_t *d, ds_pdo_t *p, const co_frame_t *f)
{
    unsigned off = 0;
    for (unsigned i = 0; i < p->count; i++) {
        unsigned bytes = (p->map[i] & 0xFFu) / 8u;
        if (off + bytes > f->dlc) {
            return; /* too short: CiA 301 would send EMCY 0x8210 */
        }
        uint32_t v = rd_le(&f->data[off], bytes);
        uint8_t sz = (uint8_t)bytes;
        (void)od_access(d, (uint16_t)(p->map[i] >> 16), (uint8_t)(p->map[i] >> 8), true, &v, &sz);
        off += bytes;
    }
    d->rpdos++;
}

static void tpdo_send(ds_t *d, ds_pdo_t *p)
{
    uint8_t b[8] = {0};
    unsigned off = 0;
    for (unsigned i = 0; i < p->count; i++) {
        unsigned bytes = (p->map[i] & 0xFFu) / 8u;
        uint32_t v = 0;
        uint8_t sz = 0;
        (void)od_access(d, (uint16_t)(p->map[i] >> 16), (uint8_t)(p->map[i] >> 8), false, &v, &sz);
        if (off + bytes <= 8u) {
            wr_le(&b[off], v, bytes);
        }
        off += bytes;
    }
    emit(d, p->cob & 0x7FFu, b, (uint8_t)(off > 8u ? 8u : off));
}

void ds_rx(ds_t *d, const co_frame_t *f)
{
    if (f->id == 0x000u) {
        nmt(d, f);
        return;
    }
    if (f->id == 0x080u) {
        d->syncs++;
        if (d->nmt != 0x05u) {
            return;
        }
        for (unsigned p = 0; p < DS_PDOS; p++) {
            ds_pdo_t *t = &d->tpdo[p];
            if ((t->cob & 0x80000000u) != 0u || t->ttype == 0u || t->ttype > 240u) {
                continue;
            }
            if (++t->sync_count >= t->ttype) {
                t->sync_count = 0;
                tpdo_send(d, t);
            }
        }
        return;
    }
    if (f->id == 0x600u + d->node_id) {
        sdo_server(d, f);
        return;
    }
    if ((f->id & 0x780u) == 0x700u) {
        if ((d->hb_consumer & 0xFFFFu) != 0u && (f->id & 0x7Fu) == ((d->hb_consumer >> 16) & 0x7Fu)) {
            d->last_master_hb = d->now_ms;
            d->master_seen = true;
        }
        return;
    }
    if (d->nmt == 0x05u) {
        for (unsigned p = 0; p < DS_PDOS; p++) {
            if ((d->rpdo[p].cob & 0x80000000u) == 0u && f->id == (d->rpdo[p].cob & 0x7FFu)) {
                rpdo(d, &d->rpdo[p], f);
                return;
            }
        }
    }
}

/* ---- drive behaviour ---- */

static void set_axis_state(ds_t *d, unsigned a, co402_state_t s)
{
    ds_axis_t *x = &d->ax[a];
    if (x->state != s) {
        x->state = s;
        if (d->io.verbose && d->io.log != NULL) {
            d->io.log(d->io.ctx, co402_name(s), (int)a);
        }
    }
}

void ds_inject_fault(ds_t *d, unsigned axis, uint16_t code)
{
    if (axis >= d->axes) {
        return;
    }
    d->ax[axis].error_code = code;
    d->error_register |= (uint8_t)(0x01u | ((code & 0xF000u) == 0x2000u ? 0x02u : 0u) |
                                   ((code & 0xF000u) == 0x8000u ? 0x10u : 0u));
    set_axis_state(d, axis, CO402_FAULT_REACTION);
    send_emcy(d, code, (uint8_t)axis);
}

static int32_t approach(int32_t v, int32_t target, uint32_t rate_per_s, int32_t *rem)
{
    /* change by rate/1000 per ms, carrying the remainder */
    int64_t step_milli = (int64_t)rate_per_s + *rem;
    int32_t step = (int32_t)(step_milli / 1000);
    *rem = (int32_t)(step_milli - (int64_t)step * 1000);
    if (v < target) {
        return (int64_t)v + step > target ? target : v + step;
    }
    if (v > target) {
        return (int64_t)v - step < target ? target : v - step;
    }
    *rem = 0;
    return v;
}

static void axis_ms(ds_t *d, unsigned a)
{
    ds_axis_t *x = &d->ax[a];
    uint16_t cw = x->cw;
    bool reset_edge = (cw & 0x80u) != 0u && (x->prev_cw & 0x80u) == 0u;
    x->prev_cw = cw;
    bool dis_voltage = (cw & 0x02u) == 0u;
    bool quick_stop = (cw & 0x06u) == 0x02u;
    bool shutdown = (cw & 0x87u) == 0x06u;
    bool switch_on = (cw & 0x8Fu) == 0x07u;
    bool enable_op = (cw & 0x8Fu) == 0x0Fu;
    switch (x->state) {
    case CO402_NOT_READY:
        set_axis_state(d, a, CO402_SWITCH_ON_DISABLED);
        break;
    case CO402_SWITCH_ON_DISABLED:
        if (shutdown) set_axis_state(d, a, CO402_READY_TO_SWITCH_ON);
        break;
    case CO402_READY_TO_SWITCH_ON:
        if (dis_voltage || quick_stop) set_axis_state(d, a, CO402_SWITCH_ON_DISABLED);
        else if (switch_on || enable_op) set_axis_state(d, a, CO402_SWITCHED_ON);
        break;
    case CO402_SWITCHED_ON:
        if (dis_voltage || quick_stop) set_axis_state(d, a, CO402_SWITCH_ON_DISABLED);
        else if (shutdown) set_axis_state(d, a, CO402_READY_TO_SWITCH_ON);
        else if (enable_op) set_axis_state(d, a, CO402_OPERATION_ENABLED);
        break;
    case CO402_OPERATION_ENABLED:
        if (dis_voltage) set_axis_state(d, a, CO402_SWITCH_ON_DISABLED);
        else if (quick_stop) set_axis_state(d, a, CO402_QUICK_STOP_ACTIVE);
        else if (shutdown) set_axis_state(d, a, CO402_READY_TO_SWITCH_ON);
        else if (switch_on) set_axis_state(d, a, CO402_SWITCHED_ON);
        break;
    case CO402_QUICK_STOP_ACTIVE:
        if (dis_voltage || x->vel == 0) set_axis_state(d, a, CO402_SWITCH_ON_DISABLED); /* 605A = 2 */
        break;
    case CO402_FAULT_REACTION:
        x->vel = 0; /* the sim's fault reaction: torque off */
        set_axis_state(d, a, CO402_FAULT);
        break;
    case CO402_FAULT:
        if (reset_edge && !d->fault_latched) {
            x->error_code = 0;
            set_axis_state(d, a, CO402_SWITCH_ON_DISABLED);
            bool any = false;
            for (unsigned k = 0; k < d->axes; k++) {
                any |= d->ax[k].state == CO402_FAULT || d->ax[k].state == CO402_FAULT_REACTION;
            }
            if (!any) {
                d->error_register = 0;
                send_emcy(d, 0x0000u, (uint8_t)a); /* error reset */
            }
        }
        break;
    case CO402_UNKNOWN:
        break;
    }
    /* velocity and position */
    if (x->state == CO402_OPERATION_ENABLED && x->mode == 3) {
        x->vel = approach(x->vel, x->target, x->accel, &x->vel_rem);
    } else if (x->state == CO402_QUICK_STOP_ACTIVE) {
        x->vel = approach(x->vel, 0, x->qs_decel, &x->vel_rem);
    } else {
        x->vel = 0;
        x->vel_rem = 0;
    }
    int64_t acc = (int64_t)x->vel + x->pos_rem; /* counts/s * 1 ms = counts * 1000 */
    int32_t q = (int32_t)(acc / 1000);
    x->pos_rem = (int32_t)(acc - (int64_t)q * 1000);
    x->pos += (uint32_t)q;
}

static void ms_tick(ds_t *d)
{
    /* heartbeat consumer (MS-8 backstop): the master went silent */
    uint32_t hbc = d->hb_consumer & 0xFFFFu;
    if (hbc != 0u && d->master_seen && (uint32_t)(d->now_ms - d->last_master_hb) > hbc) {
        d->master_seen = false; /* re-armed by the next heartbeat */
        d->hb_events++;
        note(d, "heartbeat consumer timeout: fault");
        bool running = false;
        for (unsigned a = 0; a < d->axes; a++) {
            co402_state_t s = d->ax[a].state;
            if (s == CO402_OPERATION_ENABLED || s == CO402_QUICK_STOP_ACTIVE ||
                s == CO402_SWITCHED_ON || s == CO402_READY_TO_SWITCH_ON) {
                d->ax[a].error_code = 0x8130u;
                set_axis_state(d, a, CO402_FAULT_REACTION);
                running = true;
            }
        }
        d->error_register |= 0x11u;
        (void)running;
        send_emcy(d, 0x8130u, 0);
    }
    for (unsigned a = 0; a < d->axes; a++) {
        axis_ms(d, a);
    }
    if (d->hb_ms != 0u && (uint32_t)(d->now_ms - d->last_hb_tx) >= d->hb_ms) {
        d->last_hb_tx = d->now_ms;
        uint8_t b[1] = {d->nmt};
        emit(d, 0x700u + d->node_id, b, 1);
    }
    if (d->nmt == 0x05u) {
        for (unsigned p = 0; p < DS_PDOS; p++) {
            ds_pdo_t *t = &d->tpdo[p];
            if ((t->cob & 0x80000000u) == 0u && t->ttype >= 254u && t->event_ms != 0u &&
                (uint32_t)(d->now_ms - t->last_ms) >= t->event_ms) {
                t->last_ms = d->now_ms;
                tpdo_send(d, t);
            }
        }
    }
}

void ds_step(ds_t *d, uint32_t now_ms)
{
    uint32_t due = now_ms - d->now_ms;
    if (due > 100u) {
        d->now_ms = now_ms - 100u; /* bounded catch-up after a stall */
    }
    while (d->now_ms != now_ms) {
        d->now_ms++;
        ms_tick(d);
    }
}
