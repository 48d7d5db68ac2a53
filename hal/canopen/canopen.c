/* SPDX-License-Identifier: MIT */
/* CANopen master, CiA 301 + CiA 402 (canopen.h). Pure logic: frames in,
 * frames out, time as a parameter. No heap, no float, no OS; from libc only
 * memset/memcpy (the firmware rules of the MCU backends). */
#include "canopen.h"

#include <string.h>

#define COB_NMT 0x000u
#define COB_SYNC 0x080u
#define COB_EMCY 0x080u
#define COB_TPDO1 0x180u
#define COB_RPDO1 0x200u
#define COB_SDO_TX 0x580u /* server -> client */
#define COB_SDO_RX 0x600u /* client -> server */
#define COB_HB 0x700u

#define NMT_STATE_BOOT 0x00u
#define NMT_STATE_OPERATIONAL 0x05u
#define MS8_MAX_MS 200u

static bool elapsed(uint32_t now, uint32_t then, uint32_t interval)
{
    return (uint32_t)(now - then) >= interval;
}

static uint32_t rd_le(const uint8_t *p, unsigned n)
{
    uint32_t v = 0;
    for (unsigned i = 0; i < n; i++) {
        v |= (uint32_t)p[i] << (8u * i);
    }
    return v;
}

/* Fixed-width forms (no loop; the PDO path runs every tick). */
static uint16_t rd_u16(const uint8_t *p)
{
    return (uint16_t)((uint32_t)p[0] | ((uint32_t)p[1] << 8));
}

static uint32_t rd_u32(const uint8_t *p)
{
    return co_get_le32(p);
}

/* CiA 402 statusword -> state (CiA 402-2 table 30): the state is given by
 * bits 0..3, 5 and 6 (bit 5 only where the table masks 0x6F); the table
 * is indexed by those bits, bit 5 -> index bit 4, bit 6 -> index bit 5.
 * One load per TPDO instead of a chain of up to eight tests. */
static const uint8_t k_sw_state[64] = {
    [0x00] = CO402_NOT_READY,          /* xxxx xxxx x0xx 0000 */
    [0x10] = CO402_NOT_READY,
    [0x20] = CO402_SWITCH_ON_DISABLED, /* xxxx xxxx x1xx 0000 */
    [0x30] = CO402_SWITCH_ON_DISABLED,
    [0x11] = CO402_READY_TO_SWITCH_ON, /* xxxx xxxx x01x 0001 */
    [0x13] = CO402_SWITCHED_ON,        /* xxxx xxxx x01x 0011 */
    [0x17] = CO402_OPERATION_ENABLED,  /* xxxx xxxx x01x 0111 */
    [0x07] = CO402_QUICK_STOP_ACTIVE,  /* xxxx xxxx x00x 0111 */
    [0x0F] = CO402_FAULT_REACTION,     /* xxxx xxxx x0xx 1111 */
    [0x1F] = CO402_FAULT_REACTION,
    [0x08] = CO402_FAULT,              /* xxxx xxxx x0xx 1000 */
    [0x18] = CO402_FAULT,
};

co402_state_t co402_decode(uint16_t sw)
{
    return (co402_state_t)k_sw_state[(sw & 0x0Fu) | ((sw >> 1) & 0x30u)];
}

const char *co402_name(co402_state_t s)
{
    switch (s) {
    case CO402_NOT_READY: return "not ready to switch on";
    case CO402_SWITCH_ON_DISABLED: return "switch on disabled";
    case CO402_READY_TO_SWITCH_ON: return "ready to switch on";
    case CO402_SWITCHED_ON: return "switched on";
    case CO402_OPERATION_ENABLED: return "operation enabled";
    case CO402_QUICK_STOP_ACTIVE: return "quick stop active";
    case CO402_FAULT_REACTION: return "fault reaction active";
    case CO402_FAULT: return "fault";
    case CO402_UNKNOWN: break;
    }
    return "unknown";
}

const char *co_node_state_name(co_node_state_t s)
{
    switch (s) {
    case CO_NODE_IDLE: return "idle";
    case CO_NODE_WAIT_BOOT: return "wait-boot";
    case CO_NODE_CONFIG: return "config";
    case CO_NODE_OPERATIONAL: return "operational";
    case CO_NODE_OFFLINE: return "offline";
    }
    return "?";
}

/* Controlword commands (CiA 402-2 table 28): shutdown 0x06, switch on
 * 0x07, enable operation 0x0F, disable voltage 0x00, quick stop 0x02;
 * fault reset is the rising edge of 0x80. Per state: [0] the firmware
 * wants no torque, [1] it wants the drive enabled. */
static const uint8_t k_next_cw[2][CO402_FAULT + 1] = {
    /* without torque: quick stop (bit 2 low, bit 1 high) from a running
     * drive; the other states are already torque-free: disable voltage */
    {[CO402_OPERATION_ENABLED] = 0x02u, [CO402_QUICK_STOP_ACTIVE] = 0x02u},
    /* towards operation enabled; quick stop active: disable voltage, then
     * again; not ready / fault reaction: wait (0); fault: see below */
    {[CO402_UNKNOWN] = 0x06u, [CO402_SWITCH_ON_DISABLED] = 0x06u,
     [CO402_READY_TO_SWITCH_ON] = 0x07u, [CO402_SWITCHED_ON] = 0x0Fu,
     [CO402_OPERATION_ENABLED] = 0x0Fu},
};

uint16_t co402_next_controlword(co402_state_t s, bool want_enable, bool fault_edge)
{
    if (s == CO402_FAULT) {
        return (want_enable && fault_edge) ? 0x0080u : 0x0000u;
    }
    if ((unsigned)s > (unsigned)CO402_FAULT) {
        return want_enable ? 0x0006u : 0x0000u; /* (no such state: as unknown) */
    }
    return k_next_cw[want_enable ? 1 : 0][s];
}

void co_master_cfg_default(co_master_cfg_t *cfg)
{
    memset(cfg, 0, sizeof(*cfg));
    cfg->nodes = 1;
    cfg->node[0].node_id = 1;
    cfg->node[0].axes = 1;
    cfg->node[0].axis_offset = 0x800u;
    cfg->node[1].node_id = 2;
    cfg->node[1].axes = 1;
    cfg->node[1].axis_offset = 0x800u;
    cfg->master_id = 0x7Fu;
    cfg->hb_producer_ms = 100u;
    cfg->hb_consumer_ms = 200u;
    cfg->master_hb_ms = 50u;
    cfg->drive_consumer_ms = 200u;
    cfg->sdo_timeout_ms = 50u;
    cfg->sdo_retries = 3u;
    cfg->boot_wait_ms = 1000u;
    cfg->retry_ms = 1000u;
    cfg->fault_reset_ms = 500u;
    cfg->reset_on_start = true;
    cfg->sync = true;
}

/* ---- transmit: every frame is handed on by value ---- */

#if CO_TXQ_LEN > 0
/* The master's own queue (co_master_pop_tx drains it). */
static bool txq_send(co_master_t *m, uint32_t id, uint32_t dlc, uint32_t lo, uint32_t hi)
{
    if ((uint32_t)(m->tx_head - m->tx_tail) >= CO_TXQ_LEN) {
        return false;
    }
    co_frame_fill(&m->txq[m->tx_head % CO_TXQ_LEN], id, dlc, lo, hi);
    m->tx_head++;
    return true;
}
#endif

/* One frame: data bytes 0..3 = lo, 4..7 = hi, little-endian (the bytes
 * past dlc are 0 in lo / hi). Dropped and counted when the queue (the
 * transport) is full. */
static void send(co_master_t *m, uint32_t id, uint32_t dlc, uint32_t lo, uint32_t hi)
{
#if CO_TXQ_LEN > 0
    bool taken = txq_send(m, id, dlc, lo, hi);
#else
    bool taken = co_port_send(id, dlc, lo, hi);
#endif
    if (!taken) {
        m->tx_overflow++;
    }
}

#if CO_TXQ_LEN > 0
bool co_master_pop_tx(co_master_t *m, co_frame_t *out)
{
    if (m->tx_head == m->tx_tail) {
        return false;
    }
    *out = m->txq[m->tx_tail % CO_TXQ_LEN];
    m->tx_tail++;
    return true;
}

void co_master_unpop_tx(co_master_t *m)
{
    m->tx_tail--;
}
#endif

/* ---- node life cycle ---- */

static void set_state(co_node_t *n, co_node_state_t s, uint32_t now)
{
    n->state = s;
    n->since_ms = now;
}

static void forget_status(co_node_t *n)
{
    for (unsigned a = 0; a < CO_MAX_AXES; a++) {
        n->axis[a].have_status = false;
        n->axis[a].state = (uint8_t)CO402_UNKNOWN;
    }
}

/* The start-up configuration of a node: its two heartbeat objects, then
 * per axis a the steps of k_axis_steps, which are the same for every axis
 * but for the object indices (+ a for the RPDO objects, + 2a for the
 * TPDOs', + a * axis_offset for the CiA 402 objects), the COB-IDs
 * (+ 0x100 or 0x200 per axis, + the node id) and the mapped objects
 * (+ a * axis_offset). Per axis: three PDOs (disable (COB-ID bit 31),
 * clear the map, write the entries, set the count, transmission type,
 * enable), the mode of operation, the read back of the maps and the mode
 * display. */
typedef struct {
    uint8_t idx;   /* CS_I_*: the object index (k_cs_index), and what is added per axis */
    uint8_t sub;
    uint8_t flags; /* CS_* */
    uint8_t v;     /* the value; with CS_V_COB a k_cs_cob entry, with CS_V_MAP a k_cs_map one */
} co_step_tpl_t;

#define CS_SIZE 0x07u    /* 1, 2 or 4 bytes */
#define CS_UP 0x08u      /* upload: read back and compare */
#define CS_COB_OFF 0x10u /* the COB-ID with bit 31 (PDO disabled) */
#define CS_V_COB 0x40u   /* value: base + mult * a + node id, k_cs_cob[v] = mult << 16 | base */
#define CS_V_MAP 0x80u   /* value: k_cs_map[v] (index << 16 | bits), the index + a * axis_offset */

/* Object indices: + a (RPDO objects), + 2a (TPDO objects), + a *
 * axis_offset (CiA 402 objects). */
enum { CS_I_RPDO, CS_I_RMAP, CS_I_TPDOA, CS_I_TMAPA, CS_I_TPDOB, CS_I_TMAPB, CS_I_MODE, CS_I_MODED };
static const uint16_t k_cs_index[] = {0x1400u, 0x1600u, 0x1800u, 0x1A00u,
                                      0x1801u, 0x1A01u, 0x6060u, 0x6061u};
/* RPDO(1+a): COB-ID 0x200 + 0x100 a + id, type 0xFF; TPDO(1+2a): 0x180 +
 * 0x200 a + id, type 1; TPDO(2+2a): 0x280 + 0x200 a + id, type 1. */
enum { CS_C_RPDO, CS_C_TPDOA, CS_C_TPDOB };
static const uint32_t k_cs_cob[] = {0x100u << 16 | COB_RPDO1, 0x200u << 16 | COB_TPDO1,
                                    0x200u << 16 | (COB_TPDO1 + 0x100u)};
enum { CS_M_CW, CS_M_TV, CS_M_SW, CS_M_POS, CS_M_VEL };
static const uint32_t k_cs_map[] = {0x6040u << 16 | 16u, 0x60FFu << 16 | 32u, 0x6041u << 16 | 16u,
                                    0x6064u << 16 | 32u, 0x606Cu << 16 | 32u};

#define DL(i, s, n, f, v) {(i), (s), (uint8_t)((n) | (f)), (v)}
#define UP(i, s, n, f, v) {(i), (s), (uint8_t)((n) | CS_UP | (f)), (v)}
static const co_step_tpl_t k_axis_steps[CO_CFG_STEPS_PER_AXIS] = {
    DL(CS_I_RPDO, 1u, 4u, CS_V_COB | CS_COB_OFF, CS_C_RPDO),
    DL(CS_I_RMAP, 0u, 1u, 0u, 0u),
    DL(CS_I_RMAP, 1u, 4u, CS_V_MAP, CS_M_CW),
    DL(CS_I_RMAP, 2u, 4u, CS_V_MAP, CS_M_TV),
    DL(CS_I_RMAP, 0u, 1u, 0u, 2u),
    DL(CS_I_RPDO, 2u, 1u, 0u, 0xFFu),
    DL(CS_I_RPDO, 1u, 4u, CS_V_COB, CS_C_RPDO),
    DL(CS_I_TPDOA, 1u, 4u, CS_V_COB | CS_COB_OFF, CS_C_TPDOA),
    DL(CS_I_TMAPA, 0u, 1u, 0u, 0u),
    DL(CS_I_TMAPA, 1u, 4u, CS_V_MAP, CS_M_SW),
    DL(CS_I_TMAPA, 2u, 4u, CS_V_MAP, CS_M_POS),
    DL(CS_I_TMAPA, 0u, 1u, 0u, 2u),
    DL(CS_I_TPDOA, 2u, 1u, 0u, 1u),
    DL(CS_I_TPDOA, 1u, 4u, CS_V_COB, CS_C_TPDOA),
    DL(CS_I_TPDOB, 1u, 4u, CS_V_COB | CS_COB_OFF, CS_C_TPDOB),
    DL(CS_I_TMAPB, 0u, 1u, 0u, 0u),
    DL(CS_I_TMAPB, 1u, 4u, CS_V_MAP, CS_M_VEL),
    DL(CS_I_TMAPB, 0u, 1u, 0u, 1u),
    DL(CS_I_TPDOB, 2u, 1u, 0u, 1u),
    DL(CS_I_TPDOB, 1u, 4u, CS_V_COB, CS_C_TPDOB),
    DL(CS_I_MODE, 0u, 1u, 0u, 3u), /* profile velocity */
    UP(CS_I_RMAP, 0u, 1u, 0u, 2u),
    UP(CS_I_RMAP, 1u, 4u, CS_V_MAP, CS_M_CW),
    UP(CS_I_RMAP, 2u, 4u, CS_V_MAP, CS_M_TV),
    UP(CS_I_TMAPA, 0u, 1u, 0u, 2u),
    UP(CS_I_TMAPA, 1u, 4u, CS_V_MAP, CS_M_SW),
    UP(CS_I_TMAPA, 2u, 4u, CS_V_MAP, CS_M_POS),
    UP(CS_I_TMAPB, 0u, 1u, 0u, 1u),
    UP(CS_I_TMAPB, 1u, 4u, CS_V_MAP, CS_M_VEL),
    UP(CS_I_MODED, 0u, 1u, 0u, 3u), /* mode display */
};

unsigned co_cfg_step_count(const co_master_t *m, unsigned node)
{
    if (node >= m->cfg.nodes) {
        return 0u;
    }
    return CO_CFG_STEPS(m->cfg.node[node].axes);
}

bool co_cfg_step(const co_master_t *m, unsigned node, unsigned k, co_sdo_step_t *out)
{
    if (node >= m->cfg.nodes) {
        return false;
    }
    const co_node_cfg_t *nc = &m->cfg.node[node];
    if (k >= CO_CFG_STEPS(nc->axes)) {
        return false;
    }
    if (k < 2u) {
        /* the drive's heartbeat producer, and its consumer of ours */
        out->index = k == 0u ? 0x1017u : 0x1016u;
        out->sub = (uint8_t)k;
        out->size = k == 0u ? 2u : 4u;
        out->upload = false;
        out->value = k == 0u ? m->cfg.hb_producer_ms
                             : ((uint32_t)m->cfg.master_id << 16) | m->cfg.drive_consumer_ms;
        return true;
    }
    unsigned a = (k - 2u) / CO_CFG_STEPS_PER_AXIS;
    const co_step_tpl_t *t = &k_axis_steps[(k - 2u) % CO_CFG_STEPS_PER_AXIS];
    uint32_t off = (uint16_t)(a * nc->axis_offset);
    uint32_t f = t->flags;
    uint32_t ic = t->idx;
    uint32_t idx_add = ic <= CS_I_RMAP ? a : ic <= CS_I_TMAPB ? 2u * a : off;
    uint32_t v = t->v;
    if ((f & CS_V_COB) != 0u) {
        uint32_t c = k_cs_cob[v];
        v = ((f & CS_COB_OFF) != 0u ? 0x80000000u : 0u) | ((c & 0xFFFFu) + (c >> 16) * a + nc->node_id);
    } else if ((f & CS_V_MAP) != 0u) {
        v = k_cs_map[v] + (off << 16); /* the object index + off, 16 bits */
    }
    out->index = (uint16_t)(k_cs_index[ic] + idx_add);
    out->sub = t->sub;
    out->size = (uint8_t)(f & CS_SIZE);
    out->upload = (f & CS_UP) != 0u;
    out->value = v;
    return true;
}

_Static_assert(CO_CFG_STEPS_MAX <= 255u, "n_steps and step are uint8_t");

/* Loads step n->step of node ni into n->cur. */
static void load_step(const co_master_t *m, unsigned ni, co_node_t *n)
{
    if (!co_cfg_step(m, ni, n->step, &n->cur)) {
        memset(&n->cur, 0, sizeof(n->cur)); /* cannot happen: step < n_steps */
    }
}

static void send_nmt(co_master_t *m, uint8_t cmd, uint8_t node_id)
{
    send(m, COB_NMT, 2u, cmd | ((uint32_t)node_id << 8), 0u);
}

/* Expedited SDO request (CiA 301 7.2.4.3.3): initiate upload 0x40, or
 * initiate download 0x23 | (4 - size) << 2 with the value's size bytes. */
static void send_sdo(co_master_t *m, const co_node_t *n, uint8_t node_id)
{
    const co_sdo_step_t *s = &n->cur;
    uint32_t cmd = 0x40u;
    uint32_t value = 0u;
    if (!s->upload) {
        cmd = 0x23u | ((4u - s->size) << 2);
        value = s->size >= 4u ? s->value : s->value & ((1u << (8u * s->size)) - 1u);
    }
    send(m, COB_SDO_RX + node_id, 8u,
         cmd | ((uint32_t)s->index << 8) | ((uint32_t)s->sub << 24), value);
}

static void begin_config(co_master_t *m, unsigned ni, uint32_t now)
{
    co_node_t *n = &m->node[ni];
    uint8_t id = m->cfg.node[ni].node_id;
    send_nmt(m, CO_NMT_PREOP, id); /* PDO mapping may only change in pre-operational */
    n->n_steps = (uint8_t)co_cfg_step_count(m, ni);
    n->step = 0;
    load_step(m, ni, n);
    forget_status(n);
    n->hb_seen = false;
    n->fault_edge = false;
    set_state(n, CO_NODE_CONFIG, now);
    n->sdo_busy = true;
    n->sdo_tries = 0;
    n->sdo_sent_ms = now;
    send_sdo(m, n, id);
}

static void go_offline(co_master_t *m, unsigned ni, uint32_t now)
{
    co_node_t *n = &m->node[ni];
    n->sdo_busy = false;
    forget_status(n);
    set_state(n, CO_NODE_OFFLINE, now);
    (void)m;
}

static void config_done(co_master_t *m, unsigned ni, uint32_t now)
{
    co_node_t *n = &m->node[ni];
    n->sdo_busy = false;
    n->config_count++;
    send_nmt(m, CO_NMT_START, m->cfg.node[ni].node_id);
    set_state(n, CO_NODE_OPERATIONAL, now);
    n->last_hb_ms = now; /* the consumer starts now: first heartbeat due within hb_consumer */
    n->nmt_state = 0x7Fu;
}

static void config_fail(co_master_t *m, unsigned ni, uint32_t now)
{
    co_node_t *n = &m->node[ni];
    n->config_fail++;
    n->fail_index = n->cur.index;
    n->fail_sub = n->cur.sub;
    go_offline(m, ni, now);
}

void co_master_init(co_master_t *m, const co_master_cfg_t *cfg)
{
    /* Clamped in a local copy (scalars for the compiler: a configuration
     * known at build time is clamped at build time), then stored. */
    co_master_cfg_t c = *cfg;
    if (c.nodes < 1u) {
        c.nodes = 1;
    }
    if (c.nodes > CO_MAX_NODES) {
        c.nodes = CO_MAX_NODES;
    }
    for (unsigned i = 0; i < CO_MAX_NODES; i++) {
        if (c.node[i].axes < 1u) {
            c.node[i].axes = 1;
        }
        if (c.node[i].axes > CO_MAX_AXES) {
            c.node[i].axes = CO_MAX_AXES;
        }
        c.node[i].node_id &= 0x7Fu;
    }
    if (c.hb_consumer_ms == 0u || c.hb_consumer_ms > MS8_MAX_MS) {
        c.hb_consumer_ms = MS8_MAX_MS;
    }
    if (c.drive_consumer_ms == 0u || c.drive_consumer_ms > MS8_MAX_MS) {
        c.drive_consumer_ms = MS8_MAX_MS;
    }
    if (c.hb_producer_ms == 0u || c.hb_producer_ms >= c.hb_consumer_ms) {
        c.hb_producer_ms = (uint16_t)(c.hb_consumer_ms / 2u);
    }
    if (c.master_hb_ms == 0u || c.master_hb_ms >= c.drive_consumer_ms) {
        c.master_hb_ms = (uint16_t)(c.drive_consumer_ms / 4u);
    }
    if (c.sdo_timeout_ms == 0u) {
        c.sdo_timeout_ms = 50u;
    }
    if (c.retry_ms == 0u) {
        c.retry_ms = 1000u;
    }
    memset(m, 0, sizeof(*m));
    m->cfg = c;
    for (unsigned i = 0; i < CO_MAX_NODES; i++) {
        uint8_t id = c.node[i].node_id;
        m->rx_node_id[i] = (i < c.nodes && id != 0u) ? id : 0xFFu;
    }
}

void co_master_start(co_master_t *m, uint32_t now_ms)
{
    m->started = true;
    m->last_master_hb_ms = now_ms - m->cfg.master_hb_ms; /* first one at once */
    for (unsigned i = 0; i < m->cfg.nodes; i++) {
        if (m->cfg.reset_on_start) {
            co_master_nmt(m, i, CO_NMT_RESET_NODE, now_ms);
        } else {
            begin_config(m, i, now_ms);
        }
    }
}

static void wait_boot(co_node_t *n, uint8_t command, uint32_t now)
{
    if (command == CO_NMT_RESET_NODE || command == CO_NMT_RESET_COMM) {
        n->sdo_busy = false;
        set_state(n, CO_NODE_WAIT_BOOT, now);
    }
}

void co_master_nmt(co_master_t *m, unsigned node, uint8_t command, uint32_t now_ms)
{
    if (node >= CO_MAX_NODES) {
        send_nmt(m, command, 0);
        for (unsigned i = 0; i < m->cfg.nodes; i++) {
            wait_boot(&m->node[i], command, now_ms);
        }
    } else if (node < m->cfg.nodes) {
        send_nmt(m, command, m->cfg.node[node].node_id);
        wait_boot(&m->node[node], command, now_ms);
    }
}

/* ---- receive ---- */

/* The index of the node with node id nid (0..127), or CO_MAX_NODES when
 * it is none of ours (rx_node_id, set by co_master_init: node id 0 and
 * unused nodes match nothing). At most two nodes: no loop. */
_Static_assert(CO_MAX_NODES <= 2u, "node_index compares two ids");
static unsigned node_index(const co_master_t *m, uint32_t nid)
{
    if (nid == m->rx_node_id[0]) {
        return 0u;
    }
    if (CO_MAX_NODES > 1u && nid == m->rx_node_id[CO_MAX_NODES - 1u]) {
        return CO_MAX_NODES - 1u;
    }
    return CO_MAX_NODES;
}

static void rx_sdo(co_master_t *m, unsigned ni, const co_frame_t *f, uint32_t now)
{
    co_node_t *n = &m->node[ni];
    if (n->state != CO_NODE_CONFIG || !n->sdo_busy || f->dlc != 8u) {
        m->rx_ignored++;
        return;
    }
    const co_sdo_step_t *s = &n->cur;
    uint16_t idx = rd_u16(&f->data[1]);
    if (idx != s->index || f->data[3] != s->sub) {
        m->rx_ignored++; /* a late answer to an earlier try */
        return;
    }
    uint8_t cmd = f->data[0];
    bool ok = false;
    if (cmd == 0x80u) {
        n->sdo_aborts++;
        n->last_abort = rd_u32(&f->data[4]);
    } else if (!s->upload) {
        ok = cmd == 0x60u;
    } else if ((cmd & 0xE0u) == 0x40u && (cmd & 0x02u) != 0u) {
        unsigned size = (cmd & 0x01u) != 0u ? 4u - ((cmd >> 2) & 3u) : 4u;
        uint32_t v = rd_le(&f->data[4], size);
        uint32_t mask = s->size >= 4u ? 0xFFFFFFFFu : ((1u << (8u * s->size)) - 1u);
        ok = (v & mask) == (s->value & mask);
    }
    if (!ok) {
        config_fail(m, ni, now);
        return;
    }
    n->step++;
    if (n->step >= n->n_steps) {
        config_done(m, ni, now);
        return;
    }
    load_step(m, ni, n);
    n->sdo_tries = 0;
    n->sdo_sent_ms = now;
    send_sdo(m, n, m->cfg.node[ni].node_id);
}

static void rx_hb(co_master_t *m, unsigned ni, const co_frame_t *f, uint32_t now)
{
    co_node_t *n = &m->node[ni];
    if (f->dlc < 1u) {
        m->rx_ignored++;
        return;
    }
    uint8_t st = (uint8_t)(f->data[0] & 0x7Fu);
    n->last_hb_ms = now;
    n->hb_seen = true;
    n->nmt_state = st;
    if (st == NMT_STATE_BOOT) {
        /* Boot-up: the drive forgot its configuration (power cycle, reset). */
        n->boot_count++;
        n->emcy_active = false;
        begin_config(m, ni, now);
        return;
    }
    if (n->state == CO_NODE_OFFLINE) {
        begin_config(m, ni, now); /* it is back without a boot-up */
    }
}

/* TPDO(1+2a): statusword + position actual of axis a. */
static void rx_status(co_master_t *m, unsigned ni, unsigned a, const co_frame_t *f)
{
    /* (axes >= 1 after co_master_init: no test for axis 0) */
    if (a >= CO_MAX_AXES || (a > 0u && a >= m->cfg.node[ni].axes) || f->dlc < 6u) {
        m->rx_ignored++;
        return;
    }
    co_axis_t *ax = &m->node[ni].axis[a];
    uint16_t sw = rd_u16(f->data);
    ax->statusword = sw;
    ax->state = (uint8_t)co402_decode(sw);
    ax->position = (int32_t)rd_u32(&f->data[2]);
    ax->have_status = true;
}

/* TPDO(2+2a): velocity actual of axis a. */
static void rx_velocity(co_master_t *m, unsigned ni, unsigned a, const co_frame_t *f)
{
    if (a >= CO_MAX_AXES || (a > 0u && a >= m->cfg.node[ni].axes) || f->dlc < 4u) {
        m->rx_ignored++;
        return;
    }
    m->node[ni].axis[a].velocity = (int32_t)rd_u32(f->data);
}

static void rx_emcy(co_master_t *m, co_node_t *n, const co_frame_t *f)
{
    if (f->dlc < 3u) {
        m->rx_ignored++;
        return;
    }
    uint16_t code = rd_u16(f->data);
    n->emcy_register = f->data[2];
    n->emcy_count++;
    if (code == 0u) {
        n->emcy_active = false; /* error reset; the last code stays for diagnostics */
    } else {
        n->emcy_code = code;
        n->emcy_active = true;
    }
}

static void rx_frame(co_master_t *m, const co_frame_t *f, uint32_t now_ms)
{
    uint32_t id = f->id;
    unsigned i = node_index(m, id & 0x7Fu);
    /* One dispatch on the function code, COB-ID bits 10..7 (CiA 301
     * 7.3.3, predefined connection set); an id above 0x7FF, a node not
     * ours or a DLC above 8 match no case (0 = NMT, never received). */
    uint32_t fc = (i < CO_MAX_NODES && f->dlc <= 8u) ? id >> 7 : 0u;
    switch (fc) {
    case COB_HB >> 7:
        rx_hb(m, i, f, now_ms);
        break;
    case COB_TPDO1 >> 7:
        rx_status(m, i, 0u, f);
        break;
    case (COB_TPDO1 + 0x100u) >> 7:
        rx_velocity(m, i, 0u, f);
        break;
    case (COB_TPDO1 + 0x200u) >> 7:
        rx_status(m, i, 1u, f);
        break;
    case (COB_TPDO1 + 0x300u) >> 7:
        rx_velocity(m, i, 1u, f);
        break;
    case COB_SDO_TX >> 7:
        rx_sdo(m, i, f, now_ms);
        break;
    case COB_EMCY >> 7:
        rx_emcy(m, &m->node[i], f);
        break;
    default:
        m->rx_ignored++;
        break;
    }
}

void co_master_rx(co_master_t *m, const co_frame_t *f, uint32_t now_ms)
{
    if (!m->started) {
        m->rx_ignored++;
        return;
    }
    rx_frame(m, f, now_ms);
}

void co_master_rx_run(co_master_t *m, const co_frame_t *f, unsigned n, uint32_t now_ms)
{
    if (!m->started) {
        m->rx_ignored += n;
        return;
    }
    for (unsigned k = 0; k < n; k++) {
        rx_frame(m, &f[k], now_ms);
    }
}

/* ---- periodic ---- */

void co_master_step(co_master_t *m, uint32_t now_ms)
{
    if (!m->started) {
        return;
    }
    if (elapsed(now_ms, m->last_master_hb_ms, m->cfg.master_hb_ms)) {
        send(m, COB_HB + m->cfg.master_id, 1u, NMT_STATE_OPERATIONAL, 0u);
        m->last_master_hb_ms = now_ms;
    }
    for (unsigned i = 0; i < m->cfg.nodes; i++) {
        co_node_t *n = &m->node[i];
        if (n->state == CO_NODE_OPERATIONAL) { /* (the usual case first) */
            if (elapsed(now_ms, n->last_hb_ms, (uint32_t)m->cfg.hb_consumer_ms + 1u)) {
                n->hb_lost++;
                go_offline(m, i, now_ms);
            }
            continue;
        }
        switch (n->state) {
        case CO_NODE_IDLE:
        case CO_NODE_OPERATIONAL:
            break;
        case CO_NODE_WAIT_BOOT:
            if (elapsed(now_ms, n->since_ms, m->cfg.boot_wait_ms)) {
                begin_config(m, i, now_ms); /* maybe already booted: try anyway */
            }
            break;
        case CO_NODE_CONFIG:
            if (n->sdo_busy && elapsed(now_ms, n->sdo_sent_ms, m->cfg.sdo_timeout_ms)) {
                n->sdo_timeouts++;
                if (n->sdo_tries < m->cfg.sdo_retries) {
                    n->sdo_tries++;
                    n->sdo_sent_ms = now_ms;
                    send_sdo(m, n, m->cfg.node[i].node_id);
                } else {
                    config_fail(m, i, now_ms);
                }
            }
            break;
        case CO_NODE_OFFLINE:
            if (elapsed(now_ms, n->since_ms, m->cfg.retry_ms)) {
                begin_config(m, i, now_ms);
            }
            break;
        }
    }
}

void co_master_set_target(co_master_t *m, unsigned node, unsigned axis, int32_t velocity)
{
    if (node < CO_MAX_NODES && axis < CO_MAX_AXES) {
        m->node[node].axis[axis].target = velocity;
    }
}

void co_master_enable(co_master_t *m, bool on)
{
    m->want_enable = on;
}

/* Axis a exists on a node of `axes` axes (1..CO_MAX_AXES after
 * co_master_init: axis 0 always; no loop with one axis per node). */
static inline __attribute__((always_inline)) bool has_axis(unsigned a, unsigned axes)
{
    return a < CO_MAX_AXES && (a == 0u || a < axes);
}

/* An axis of the node in CiA 402 FAULT. */
static bool in_fault(const co_node_t *n, unsigned axes)
{
    bool f = false;
    for (unsigned a = 0; has_axis(a, axes); a++) {
        f |= n->axis[a].state == (uint8_t)CO402_FAULT;
    }
    return f;
}

void co_master_tick(co_master_t *m, uint32_t now_ms)
{
    bool any = false;
    bool enable = m->want_enable;
    for (unsigned i = 0; i < m->cfg.nodes; i++) {
        co_node_t *n = &m->node[i];
        if (n->state != CO_NODE_OPERATIONAL) {
            continue;
        }
        any = true;
        unsigned axes = m->cfg.node[i].axes;
        /* Fault reset: a rising edge of bit 7, held one tick, at most once per
         * fault_reset_ms, only while the firmware asks for torque. */
        if (n->fault_edge) {
            n->fault_edge = false;
        } else if (enable && in_fault(n, axes) &&
                   elapsed(now_ms, n->last_fault_reset_ms, m->cfg.fault_reset_ms)) {
            n->fault_edge = true;
            n->last_fault_reset_ms = now_ms;
        }
        for (unsigned a = 0; has_axis(a, axes); a++) {
            co_axis_t *ax = &n->axis[a];
            co402_state_t s = (co402_state_t)ax->state;
            uint16_t cw = co402_next_controlword(s, enable, n->fault_edge);
            int32_t v = (enable && s == CO402_OPERATION_ENABLED) ? ax->target : 0;
            /* RPDO(1+a): controlword (bytes 0..1), target velocity (2..5) */
            send(m, COB_RPDO1 + 0x100u * a + m->cfg.node[i].node_id, 6u,
                 cw | ((uint32_t)v << 16), (uint32_t)v >> 16);
            ax->controlword = cw;
        }
    }
    if (any && m->cfg.sync) {
        send(m, COB_SYNC, 0u, 0u, 0u);
    }
}

/* ---- status ---- */

bool co_master_online(const co_master_t *m, unsigned node)
{
    if (node >= m->cfg.nodes) {
        return false;
    }
    const co_node_t *n = &m->node[node];
    return n->state == CO_NODE_OPERATIONAL && n->hb_seen && n->nmt_state == NMT_STATE_OPERATIONAL;
}

co402_state_t co_master_axis_state(const co_master_t *m, unsigned node, unsigned axis)
{
    if (node >= m->cfg.nodes || axis >= CO_MAX_AXES) {
        return CO402_UNKNOWN;
    }
    return (co402_state_t)m->node[node].axis[axis].state; /* UNKNOWN without a statusword */
}

bool co_master_fault(const co_master_t *m, unsigned node, unsigned axis)
{
    if (node >= m->cfg.nodes) {
        return false;
    }
    co402_state_t s = co_master_axis_state(m, node, axis);
    return m->node[node].emcy_active || s == CO402_FAULT || s == CO402_FAULT_REACTION;
}

/* The status bits a CiA 402 state gives (co_master_fault, ENABLED). */
static const uint8_t k_state_bits[CO402_FAULT + 1] = {
    [CO402_OPERATION_ENABLED] = CO_AXIS_ENABLED,
    [CO402_FAULT_REACTION] = CO_AXIS_FAULT,
    [CO402_FAULT] = CO_AXIS_FAULT,
};

unsigned co_master_axis_status(const co_master_t *m, unsigned node, unsigned axis)
{
    if (node >= m->cfg.nodes || axis >= CO_MAX_AXES) {
        return 0u;
    }
    const co_node_t *n = &m->node[node];
    unsigned s = n->axis[axis].state;
    unsigned r = s <= (unsigned)CO402_FAULT ? k_state_bits[s] : 0u;
    /* co_master_online without hb_seen: operational, nmt_state is 0x7F
     * until a heartbeat sets both */
    if (n->state == CO_NODE_OPERATIONAL && n->nmt_state == NMT_STATE_OPERATIONAL) {
        r |= CO_AXIS_ONLINE;
    }
    if (n->emcy_active) {
        r |= CO_AXIS_FAULT;
    }
    return r;
}

/* floor(x / d) for x < d * 2^31 (the quotient fits 31 bits) by shift and
 * subtract: no 64-bit division, which on a Cortex-M4 would pull in libgcc's
 * __aeabi_ldivmod (the firmware keeps those out). 31 steps. */
static uint32_t div_u64_q31(uint64_t x, uint32_t d)
{
    uint32_t q = 0;
    for (unsigned b = 31u; b-- > 0u;) {
        uint64_t t = (uint64_t)d << b;
        if (x >= t) {
            x -= t;
            q |= 1u << b;
        }
    }
    return q;
}

co_speed_factor_t co_speed_factor(uint32_t counts_per_rev, uint32_t circumference_um)
{
    co_speed_factor_t f = {0u, 0u};
    if (circumference_um == 0u || counts_per_rev > CO_CPR_MAX) {
        return f;
    }
    /* floor(cpr * 1000 * 2^32 / circ) by long division (once, at start-up;
     * no 64-bit division helper on the MCU): the numerator is < 2^62. */
    uint64_t n = (uint64_t)counts_per_rev * 1000u;
    uint64_t q = 0;
    uint64_t r = 0;
    for (unsigned b = 64u; b-- > 0u;) {
        r = (r << 1) | (b >= 32u ? (n >> (b - 32u)) & 1u : 0u);
        q <<= 1;
        if (r >= circumference_um) {
            r -= circumference_um;
            q |= 1u;
        }
    }
    f.hi = (uint32_t)(q >> 32);
    f.lo = (uint32_t)q;
    return f;
}

int32_t co_speed_apply(co_speed_factor_t f, int32_t mm_s_q16)
{
    /* t = floor(|x| * F / 2^32) exactly, from two 32 x 32 -> 64 products
     * (|x| <= 2^31, F.hi < 2^30: no overflow); counts = (t + 2^15) >> 16.
     * F is F_true rounded down by < 1, so t is low by < |x| / 2^32 < 1/2:
     * the result is the exact one except within 2^-17 of a rounding tie,
     * where it can be 1 count/s lower in magnitude. */
    bool neg = mm_s_q16 < 0;
    uint32_t x = neg ? 0u - (uint32_t)mm_s_q16 : (uint32_t)mm_s_q16;
    uint64_t t = (uint64_t)x * f.hi + (((uint64_t)x * f.lo) >> 32);
    uint64_t c = (t + 0x8000u) >> 16;
    if (c > (uint64_t)INT32_MAX) {
        return neg ? INT32_MIN : INT32_MAX;
    }
    return neg ? -(int32_t)(uint32_t)c : (int32_t)(uint32_t)c;
}

int32_t co_mm_s_q16_to_counts_s(int32_t mm_s_q16, uint32_t counts_per_rev,
                                uint32_t circumference_um)
{
    if (circumference_um == 0u) {
        return 0;
    }
    /* counts/s = mm/s * cpr / (circ_um / 1000) = |mm_s_q16| * cpr * 1000 / (circ_um * 2^16),
     * rounded half away from zero: floor((num + circ * 2^15) / 2^16) / circ
     * (nested floor divisions equal the single one). */
    bool neg = mm_s_q16 < 0;
    uint64_t mag = neg ? 0u - (uint64_t)(int64_t)mm_s_q16 : (uint64_t)mm_s_q16; /* <= 2^31 */
    uint64_t num = mag * counts_per_rev;                                        /* < 2^63 */
    if (num > UINT64_MAX / 1000u) {
        return neg ? INT32_MIN : INT32_MAX;
    }
    num *= 1000u;
    uint64_t x = (num >> 16) + (((num & 0xFFFFu) + ((uint64_t)circumference_um << 15)) >> 16);
    if (x >= (uint64_t)circumference_um << 31) {
        return neg ? INT32_MIN : INT32_MAX; /* |q| >= 2^31 */
    }
    uint32_t q = div_u64_q31(x, circumference_um);
    return neg ? -(int32_t)q : (int32_t)q;
}
