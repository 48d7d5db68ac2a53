# SPDX-License-Identifier: MIT
# VM guest: enable sequence, velocity -> position feedback (direction and
# magnitude), disable; two single-axis drives, then one dual-channel drive.
start_drive 1
start_drive 2
sleep 0.2
step "two drives (nodes 1:2, right inverted)" vm_can_test bringup --motors vcan0,nodes=1:2,invert=r
step "two drives (nodes 1:2, cpr 10000)" vm_can_test bringup --motors vcan0,nodes=1:2,cpr=10000,circ=534.07
stop_drives
start_drive 3 2
sleep 0.2
step "dual-channel drive (node 3, axes 0x60xx/0x68xx)" vm_can_test bringup --motors vcan0,nodes=3
stop_drives
exit $rc
