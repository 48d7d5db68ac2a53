/* SPDX-License-Identifier: MIT */
/* The DIAG counters of the service link (docs/service.md, LK-1, HE-10):
 * one list for the firmware, which reads each value from the core
 * (src/service.c), and the host tools, which name them by index
 * (sim_host/text/service_text.c). */
#ifndef SLAMBASE_SERVICE_DIAG_H
#define SLAMBASE_SERVICE_DIAG_H

/* X(id, name, value): one counter per row, in item order (a row's position
 * is its counter index, the one the host tools name). value is how the
 * counter is read from the core, c. */
/* clang-format off */
#define DIAG_LIST(X) \
    X(frames, "link.frames_accepted", c->rx.stats.frames_accepted) \
    X(discarded, "link.bytes_discarded", c->rx.stats.bytes_discarded) \
    X(size, "link.size_overflows", c->rx.stats.size_overflows) \
    X(chk, "link.checksum_fails", c->rx.stats.checksum_fails) \
    X(trunc, "link.truncations", c->rx.stats.truncations) \
    X(cancel, "link.errors_cancelled", c->rx.stats.errors_cancelled) \
    X(errsent, "link.error_frames_sent", c->link.error_frames_sent) \
    X(qover, "link.queue_overflows", c->rx.stats.frames_dropped) \
    X(loop, "link.looped_back", c->link.looped_back) \
    X(answers, "link.answers_sent", c->link.answers_sent) \
    X(apperr, "link.app_errors_sent", c->link.app_errors_sent) \
    X(lat, "link.max_latency_ms", c->link.max_latency_ms) \
    X(overrun, "link.rx_overruns", c->link.rx_overruns) \
    X(sessions, "link.session_resets", c->link.session_resets) \
    X(wd, "motion.watchdog_expiries", c->motion.wd_expiries) \
    X(live, "motion.link_expiries", c->motion.link_expiries) \
    X(vy, "motion.vy_ignored", c->motion.vy_ignored) \
    X(hover, "health.overflows", c->health.overflows) \
    X(bqdrop, "basecmd.dropped_full", c->bq.dropped_full) \
    X(bqexp, "basecmd.expired", c->bq.expired) \
    X(events, "events.seen", c->events.seen) \
    X(evunk, "events.unknown", c->events.unknown) \
    X(rej_l, "odom.rejected_l", odom_rejected_total(&c->odom, 0u)) \
    X(rej_r, "odom.rejected_r", odom_rejected_total(&c->odom, 1u))
/* clang-format on */


#define DIAG_ID(id, name, value) DIAG_##id,
enum { DIAG_LIST(DIAG_ID) DIAG_COUNT };
#undef DIAG_ID

#endif
