# SPDX-License-Identifier: MIT
# Sourced by the VM runners (can/vmtest.sh, gpio_vm.sh): the guest's clock
# under TCG (docs/quality.md "Dependable under load").
#
# With -icount the guest's virtual time advances with the instructions it
# executes (2^shift ns each, shift 3: 125 M instructions per guest second),
# not with the host's wall clock. A QEMU thread that a loaded host
# deschedules for 300 ms then shows the guest no 300 ms gap, and the
# protocol timers that run inside the guest (CANopen heartbeat 100/200 ms,
# SYNC, the 20 ms debounce, the 10 ms control tick) are measured on the
# clock of the thing under test, as on a real base whose CPU is not
# shared. sleep=off lets idle guest time pass at once, so a run is faster
# than real time on an idle host and merely slower on a loaded one.
# SB_VM_ICOUNT=off restores the host clock; SB_VM_ICOUNT_SHIFT sets shift.
vm_clock_opts() { # $1 = accel
    [ "$1" = tcg ] && [ "${SB_VM_ICOUNT:-on}" != off ] &&
        echo "-icount shift=${SB_VM_ICOUNT_SHIFT:-3},sleep=off"
}
vm_clock_note() { # $1 = accel
    if [ "$1" = tcg ] && [ "${SB_VM_ICOUNT:-on}" != off ]; then
        echo "guest clock: TCG -icount shift=${SB_VM_ICOUNT_SHIFT:-3}, virtual time (host load slows the run, not the guest's timers)"
    else
        echo "guest clock: host time ($1; host load stretches the guest's timers)"
    fi
}
