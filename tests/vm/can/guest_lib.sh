# SPDX-License-Identifier: MIT
# Sourced by the guest scripts (inside the VM): start/stop drive simulators.
rc=0
start_drive() { # node [channels] [extra...]
    n=$1; shift
    ch=1
    if [ $# -gt 0 ]; then ch=$1; shift; fi
    vm_drive_sim --can vcan0 --node "$n" --channels "$ch" "$@" > /tmp/drive$n.log 2>&1 &
    eval "DRIVE$n=$!"
}
stop_drives() {
    for p in $(jobs -p); do kill "$p" 2>/dev/null; done
    wait 2>/dev/null
    for f in /tmp/drive*.log; do [ -f "$f" ] && sed 's/^/  /' "$f"; rm -f "$f"; done
}
step() { # name command...
    name=$1; shift
    echo "== $name"
    if "$@"; then echo "ok: $name"; else echo "FAILED: $name"; rc=1; fi
}
