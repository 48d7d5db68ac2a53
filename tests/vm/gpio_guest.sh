#!/bin/sh
# SPDX-License-Identifier: MIT
# /init of the GPIO VM tests (busybox): loads configfs, irq_sim and
# gpio-sim, creates chip "sb-robot" with named lines through configfs, runs
# the case named in /etc/sb-case, prints VMTEST-RC=<rc> and powers off
# through isa-debug-exit.
export PATH=/bin
mount -t proc proc /proc
mount -t sysfs sys /sys
mount -t devtmpfs dev /dev
mkdir -p /dev/pts
mount -t devpts -o ptmxmode=0666 devpts /dev/pts
mount -t tmpfs tmp /tmp

finish() {
    echo "VMTEST: done at uptime $(cut -d' ' -f1 /proc/uptime)s"
    echo "VMTEST-RC=$1"
    # qemu exits with (rc << 1) | 1; the console line above is the result.
    printf "\\$(printf '%03o' "$1")" | dd of=/dev/port bs=1 seek=244 count=1 2>/dev/null
    poweroff -f
}

case=$(cat /etc/sb-case)
echo "VMTEST: kernel $(uname -r), case $case, uptime $(cut -d' ' -f1 /proc/uptime)s," \
    "clocksource $(cat /sys/devices/system/clocksource/clocksource0/current_clocksource)"
for m in configfs irq_sim gpio-sim; do
    insmod /lib/sb/$m.ko 2>/tmp/insmod.err || {
        cat /tmp/insmod.err
        echo "FAIL: insmod $m"
        finish 2
    }
done
grep -q " /sys/kernel/config " /proc/mounts || mount -t configfs none /sys/kernel/config

# Line layout. Unit cases: outputs and inputs of gpio_vm_test.c.
# e2e: the map below (bumpers active-low: pulled up = released).
if [ "$case" = e2e ]; then
    names="bumper-fl bumper-fr ncmd motor-en led-fault led-wait beeper spare"
else
    names="out-ncmd out-enable out-led in-bounce in-edge in-edge-al out-beep spare"
fi
D=/sys/kernel/config/gpio-sim/sb
mkdir $D $D/bank0 || { echo "FAIL: gpio-sim configfs"; finish 2; }
echo sb-robot >$D/bank0/label
echo 8 >$D/bank0/num_lines
i=0
for n in $names; do
    mkdir $D/bank0/line$i
    echo "$n" >$D/bank0/line$i/name
    i=$((i + 1))
done
echo 1 >$D/live || { echo "FAIL: gpio-sim live"; finish 2; }
DEV=$(cat $D/dev_name)
CHIP=$(cat $D/bank0/chip_name)
SIM=/sys/devices/platform/$DEV/$CHIP
echo "gpio-sim: $DEV/$CHIP label $(cat /sys/bus/gpio/devices/$CHIP/../label 2>/dev/null || echo sb-robot), lines: $names"

pull() { echo "$2" >$SIM/sim_gpio$1/pull; }

# Reads "key: value" of a basectl answer.
field() { sed -n "s/^$1: //p"; }

e2e() {
    B="basectl --port /tmp/base --timeout 3000"
    pull 0 pull-up
    pull 1 pull-up
    cat >/tmp/sb.map <<'EOF'
# front bumpers on input bits 0/1 (safety.sensor defaults), active-low switches
input 0 bumper-fl active-low 5
input 1 bumper-fr active-low 5
output ncmd ncmd active-low
output enable motor-en
output led_fault led-fault
output led_wait led-wait
output beeper beeper
EOF
    slambase-sim --link /tmp/base --gpio chip:sb-robot,map=/tmp/sb.map --quiet >/tmp/sim.log 2>&1 &
    simpid=$!
    n=0
    while [ ! -e /tmp/base ] && [ $n -lt 100 ]; do
        sleep 0.1
        n=$((n + 1))
    done
    cat /tmp/sim.log
    [ -e /tmp/base ] || { echo "FAIL: slambase-sim did not start"; return 1; }
    fails=0
    check() { # check "what" condition...
        what=$1
        shift
        if "$@"; then echo "  ok: $what"; else echo "  FAIL: $what"; fails=$((fails + 1)); fi
    }
    $B info >/tmp/info.txt 2>&1
    check "basectl info answers over the pty" [ $? = 0 ]
    t=$($B bumpers | field triggered)
    check "bumpers released: triggered '$t'" [ "$t" = "(none)" ]
    # control run: forward motion happens without the bumper
    l0=$($B motor | field left_mm)
    $B drive 0.2 0 --for 1 >/dev/null
    l1=$($B motor | field left_mm)
    check "drive 0.2 0 without bumper moves the left wheel: $l0 -> $l1 mm" [ $((l1 - l0)) -gt 50 ]
    sleep 0.5
    # press the front-left bumper (line pulled low = active)
    pull 0 pull-down
    sleep 0.3
    t=$($B bumpers | field triggered)
    check "bumper line low: triggered '$t' has bit 0" [ "$t" = 0 ]
    r0=$($B motor | field right_mm)
    l0=$($B motor | field left_mm)
    $B drive 0.2 0 --for 1 >/dev/null
    l1=$($B motor | field left_mm)
    r1=$($B motor | field right_mm)
    still=0
    [ $((l1 - l0)) -le 2 ] && [ $((r1 - r0)) -le 2 ] && still=1
    check "drive 0.2 0 with bumper: no forward wheel motion ($l0 -> $l1, $r0 -> $r1 mm)" [ $still = 1 ]
    # backing away stays allowed (SI-5)
    $B drive -0.1 0 --for 1 >/dev/null
    l2=$($B motor | field left_mm)
    check "drive -0.1 0 with bumper reverses: $l1 -> $l2 mm" [ $((l2 - l1)) -lt -20 ]
    # release: inhibit ends after the hold time, forward again
    pull 0 pull-up
    sleep 0.6
    t=$($B bumpers | field triggered)
    check "bumper released again: triggered '$t'" [ "$t" = "(none)" ]
    check "motor enable line is driven (value $(cat $SIM/sim_gpio3/value))" [ "$(cat $SIM/sim_gpio3/value)" = 1 ]
    kill $simpid
    wait $simpid 2>/dev/null
    echo "$([ $fails = 0 ] && echo PASS || echo FAIL): e2e, $fails failure(s)"
    [ $fails = 0 ]
}

case $case in
e2e) e2e ;;
*) gpio_vm_test "$case" sb-robot "$SIM" ;;
esac
rc=$?
dmesg | grep -E 'WARNING|BUG|Oops' && { echo "FAIL: kernel warnings"; rc=3; }
finish $rc
