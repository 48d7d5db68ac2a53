# SPDX-License-Identifier: MIT
# VM guest: kill the left drive process -> offline within 300 ms.
start_drive 1
start_drive 2
sleep 0.2
step "heartbeat loss" vm_can_test hbloss --motors vcan0,nodes=1:2 --pid "$DRIVE1"
stop_drives
exit $rc
