/* SPDX-License-Identifier: MIT */
/* The in-process Core UART of the simulator (docs/simulator.md): a byte pipe
 * between a scripted Core client and the firmware's hal_uart_read/write
 * (hal_linux_uart_set_hooks), paced at the line's byte rate each way, with
 * fault injection (noise bursts, drop windows, single flipped or dropped
 * bytes, the port closed and reopened) and the client's side of the framing.
 * Every byte the client receives carries a taint bit: set when a fault
 * touched it or a byte before it in the same stream was lost, so the client
 * can tell a verbatim firmware frame from one a fault may have made. Used by
 * the scenario runner and the soak. Host code. */
#ifndef SIM_UART_PIPE_H
#define SIM_UART_PIPE_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#define PIPE_CAP 8192u
#define PIPE_RX_CAP 4096u

typedef struct {
    uint8_t q[PIPE_CAP];
    uint8_t tag[PIPE_CAP]; /* PIPE_TAG_* per byte */
    size_t head;
    size_t len;
} pipe_fifo_t;

typedef enum { PIPE_TO_FW = 0, PIPE_TO_CLIENT = 1 } pipe_dir_t;

typedef struct {
    uint64_t *rng;        /* the noise generator (the plant's) */
    double bytes_per_ms;  /* 11.52 at 115200 baud, 10 bits per byte */
    uint32_t now_ms;
    pipe_fifo_t to_fw_q;  /* client -> wire */
    pipe_fifo_t to_fw;    /* on the wire, readable by the firmware */
    pipe_fifo_t to_cl_q;  /* firmware -> wire */
    uint8_t cl_rx[PIPE_RX_CAP];
    uint8_t cl_taint[PIPE_RX_CAP];
    size_t cl_rx_len;
    double credit_fw;
    double credit_cl;
    /* faults */
    bool noise_set;       /* noise_until / drop_until hold a time */
    bool drop_set;
    uint32_t noise_until;
    uint32_t drop_until;
    uint32_t closed_until;
    bool closed;
    unsigned flip_next[2];  /* flip one bit of the next N bytes each way */
    unsigned drop_next[2];  /* lose the next N bytes each way */
    bool taint_next_cl;     /* a byte to the client was lost: taint the next */
    bool fw_frame_hit;      /* a fault touched the frame now being sent */
    /* statistics */
    unsigned long noise_bytes;
    unsigned long dropped_bytes;
    unsigned long flipped_bytes;
    unsigned long closes;
    uint32_t last_fault_ms[2];  /* last fault event per direction */
    bool any_fault[2];
    /* the last client frame delivered to the firmware verbatim, with no
     * fault on that direction within PIPE_SETTLE_MS before its first byte */
    uint32_t clean_frame_ms;
    bool have_clean_frame;
    uint32_t frame_start_ms;
    bool frame_started;
} uart_pipe_t;

/* How long a fault may still disturb the firmware's deframer after it: the
 * byte timeout (link.byte_timeout_ms, 20 ms) plus one largest frame at
 * 115200 baud (513 bytes, 44.5 ms). */
#define PIPE_SETTLE_MS 65u

void pipe_init(uart_pipe_t *w, double bytes_per_ms, uint64_t *rng);
/* Routes the firmware's Core UART through w (NULL: back to the fd). */
void pipe_attach(uart_pipe_t *w);

/* ---- client side ---- */
/* Queues one encoded frame for the wire; returns the bytes taken. */
size_t pipe_send(uart_pipe_t *w, const uint8_t *frame, size_t n);
/* Bytes the client has queued that are not yet on the wire. */
size_t pipe_client_queued(const uart_pipe_t *w);
/* Forgets what the client has received and not yet framed. */
void pipe_client_flush(uart_pipe_t *w);

typedef struct {
    uint8_t status;        /* CMD byte of the frame (0x02 ANS, 0x03 ANS_RXERR) */
    const uint8_t *body;   /* after the CMD byte, valid until the next call */
    size_t len;
    bool tainted;          /* a fault touched a byte of it */
} pipe_frame_t;

/* The next frame with a valid XOR in the client's received bytes, skipping
 * bytes that cannot start one. False when no complete frame is there. */
bool pipe_take_frame(uart_pipe_t *w, pipe_frame_t *f);

/* ---- the wire ---- */
/* One millisecond: moves up to bytes_per_ms bytes each way, applying the
 * active faults. */
void pipe_step(uart_pipe_t *w, uint32_t now_ms);

/* ---- faults (both directions unless a direction is given); now_ms is the
 * current millisecond, before or after its pipe_step ---- */
/* About 30 % of the bytes replaced and random bytes injected towards the
 * firmware, for dur_ms. */
void pipe_noise(uart_pipe_t *w, uint32_t now_ms, uint32_t dur_ms);
/* Every byte lost, both ways, for dur_ms (a dead line). */
void pipe_drop(uart_pipe_t *w, uint32_t now_ms, uint32_t dur_ms);
/* One bit flipped in each of the next n bytes of direction d. */
void pipe_flip(uart_pipe_t *w, pipe_dir_t d, unsigned n);
/* The next n bytes of direction d lost. */
void pipe_lose(uart_pipe_t *w, pipe_dir_t d, unsigned n);
/* The client closes the port now and reopens it after dur_ms: what it had
 * queued and received is gone, bytes either way are lost while closed. */
void pipe_close(uart_pipe_t *w, uint32_t now_ms, uint32_t dur_ms);
bool pipe_is_closed(const uart_pipe_t *w);
/* True when a fault event happened in [since_ms, now] on either direction,
 * or a fault window overlaps it. */
bool pipe_fault_since(const uart_pipe_t *w, uint32_t since_ms);

#endif
