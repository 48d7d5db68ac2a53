# SPDX-License-Identifier: MIT
# VM guest: injected drive fault (SIGUSR1) -> EMCY -> fault reported, reset.
start_drive 1
start_drive 2
sleep 0.2
step "emcy" vm_can_test emcy --motors vcan0,nodes=1:2 --pid "$DRIVE1"
stop_drives
exit $rc
