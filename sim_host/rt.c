/* SPDX-License-Identifier: MIT */
/* slambase-sim --rt: SCHED_FIFO and mlockall (sched(7), mlockall(2)). */
#include "rt.h"

#include "host_parse.h"

#include <errno.h>
#include <sched.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/mman.h>

int sim_rt_parse_prio(const char *text, int *prio)
{
    long v = 0;
    if (!host_parse_long(text, &v) || v < 1 || v > 99) {
        return -1;
    }
    *prio = (int)v;
    return 0;
}

int sim_rt_enter(int prio, char *msg, size_t cap)
{
    int lo = sched_get_priority_min(SCHED_FIFO);
    int hi = sched_get_priority_max(SCHED_FIFO);
    if (prio < lo || prio > hi) {
        (void)snprintf(msg, cap, "--rt=%d: SCHED_FIFO priorities here are %d..%d", prio, lo, hi);
        return -1;
    }
    /* pages first: a page fault in the loop would cost more than the
     * scheduling latency SCHED_FIFO saves */
    if (mlockall(MCL_CURRENT | MCL_FUTURE) != 0) {
        int e = errno;
        (void)snprintf(msg, cap,
                       "--rt: mlockall failed: %s (run as root, grant CAP_IPC_LOCK: sudo setcap "
                       "cap_sys_nice,cap_ipc_lock+ep slambase-sim, or raise the memlock limit "
                       "in /etc/security/limits.conf)",
                       strerror(e));
        return -1;
    }
    struct sched_param sp;
    memset(&sp, 0, sizeof(sp));
    sp.sched_priority = prio;
    if (sched_setscheduler(0, SCHED_FIFO, &sp) != 0) {
        int e = errno;
        (void)munlockall();
        (void)snprintf(msg, cap,
                       "--rt: SCHED_FIFO priority %d not permitted: %s (run as root, grant "
                       "CAP_SYS_NICE: sudo setcap cap_sys_nice,cap_ipc_lock+ep slambase-sim, or "
                       "set rtprio in /etc/security/limits.conf)",
                       prio, strerror(e));
        return -1;
    }
    return 0;
}
