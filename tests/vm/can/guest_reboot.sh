# SPDX-License-Identifier: MIT
# VM guest: NMT reset-node from the master, then an uncommanded reboot of
# the drive (SIGUSR2) -> boot-up -> re-configured and operational again.
start_drive 1
start_drive 2
sleep 0.2
step "NMT reset" vm_can_test reboot --motors vcan0,nodes=1:2
step "drive reboot" vm_can_test sim-reboot --motors vcan0,nodes=1:2 --pid "$DRIVE1"
stop_drives
exit $rc
