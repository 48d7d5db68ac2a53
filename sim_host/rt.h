/* SPDX-License-Identifier: MIT */
/* slambase-sim --rt: the firmware process as a real-time task on a busy
 * Linux machine (docs/simulator.md "Real-time scheduling"). Host code. */
#ifndef SIM_RT_H
#define SIM_RT_H

#include <stddef.h>

#define SIM_RT_PRIO_DEFAULT 50

/* Parses the PRIO of "--rt=PRIO" (1..99). 0 and the value, or -1. */
int sim_rt_parse_prio(const char *text, int *prio);

/* Locks all current and future pages in memory (mlockall) and switches the
 * calling process to SCHED_FIFO at prio. Returns 0, or -1 with a message
 * in msg that names the cause and the fix (not permitted: root,
 * CAP_SYS_NICE + CAP_IPC_LOCK, or RLIMIT_RTPRIO / RLIMIT_MEMLOCK). On
 * failure nothing is changed. */
int sim_rt_enter(int prio, char *msg, size_t cap);

#endif
