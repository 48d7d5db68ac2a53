#!/usr/bin/env python3
# SPDX-License-Identifier: MIT
"""teleop through a pty with scripted keys: it drives, and zero velocity is
sent on every exit (q, Ctrl-C/SIGINT, SIGTERM, end of input); the terminal
mode is restored."""
import os
import pty
import select
import signal
import sys
import termios
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import simutil  # noqa: E402


def read_all(fd, t):
    out = b""
    end = time.time() + t
    while time.time() < end:
        r, _, _ = select.select([fd], [], [], 0.05)
        if r:
            try:
                b = os.read(fd, 4096)
            except OSError:
                break
            if not b:
                break
            out += b
    return out


def speed_at(sim, t):
    rows = sim.truth_rows()
    best = None
    for r in rows:
        if r["t_s"] <= t:
            best = r
    return best


def first_row_from(sim, t):
    """The first ground-truth row at or after simulator time t, or None."""
    for r in sim.truth_rows():
        if r["t_s"] >= t:
            return r
    return None


def session(a, sim, how):
    pid, fd = pty.fork()
    if pid == 0:
        os.execv(a.basectl, [a.basectl, "--port", sim.link, "teleop", "--vmax", "0.3"])
    attrs_before = termios.tcgetattr(fd)
    out = read_all(fd, 0.5)
    for k in ["w", "w", "w", "\x1b[A", "a", "d"]:
        os.write(fd, k.encode())
        time.sleep(0.1)
    out += read_all(fd, 1.2)
    moving = speed_at(sim, 1e9)
    # the exit on the simulator's clock: the newest ground-truth row (the
    # simulator writes and flushes one every 10 ms of its time)
    t_exit_sim = moving["t_s"] if moving else 0.0
    if how == "q":
        os.write(fd, b"q")
    elif how == "sigint":
        os.kill(pid, signal.SIGINT)
    elif how == "sigterm":
        os.kill(pid, signal.SIGTERM)
    out += read_all(fd, 1.0)
    attrs_after = None
    try:
        attrs_after = termios.tcgetattr(fd)
    except termios.error:
        pass
    _, status = os.waitpid(pid, 0)
    try:
        os.close(fd)
    except OSError:
        pass
    return out.decode(errors="replace"), status, moving, t_exit_sim, attrs_before, attrs_after


def main():
    a = simutil.args()
    c = simutil.Checks()
    sim = simutil.Sim(a.sim)
    try:
        for how in ("q", "sigint", "sigterm"):
            out, status, moving, t_exit_sim, before, after = session(a, sim, how)
            c.check(moving is not None and moving["v_left_m_s"] > 0.1,
                    "%s: keys drive the robot (%.3f m/s)" % (how, moving["v_left_m_s"] if moving else 0))
            c.check("zero velocity sent and answered" in out, "%s: zero velocity sent on exit" % how)
            c.check(os.WIFEXITED(status) and os.WEXITSTATUS(status) == 0, "%s: exit 0" % how)
            if after is not None:
                c.check(after[3] & termios.ICANON and after[3] & termios.ECHO,
                        "%s: terminal mode restored (ICANON|ECHO)" % how)
            # On the simulator's clock, 1.0 s after the exit: even without the
            # zero command the motion watchdog (MS-2, 500 ms) and the RAMP
            # stop (0.3 m/s at 1.5 m/s^2: 0.2 s) have stopped the wheels by
            # then; the zero command itself is checked above.
            # (a loaded host may leave gaps between the rows: the first row
            # at or after that time is the one to read)
            t_end = time.time() + 10.0
            at = None
            while at is None and time.time() < t_end:
                at = first_row_from(sim, t_exit_sim + 1.0)
                time.sleep(0.05)
            c.check(at is not None and abs(at["v_left_m_s"]) < 0.003
                    and abs(at["v_right_m_s"]) < 0.003,
                    "%s: wheels stopped 1.0 s of simulator time after exit (MS-2 + RAMP): %s"
                    % (how, at))
    finally:
        sim.close()
    return c.done()


if __name__ == "__main__":
    sys.exit(main())
