#!/bin/sh
# SPDX-License-Identifier: MIT
# /init of the GPIO VM tests (busybox): loads configfs, irq_sim and
# gpio-sim, creates chip "sb-robot" with named lines through configfs, runs
# the case named in /etc/sb-case, prints VMTEST-RC=<rc> and powers off
# through isa-debug-exit. e2e_can also loads can, can-dev, can-raw and vcan,
# brings up vcan0 and runs two slambase-drive-sim nodes (1 left, 2 right)
# that slambase-sim drives through CANopen (--motors can:vcan0,...).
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
if [ "$case" = e2e_can ]; then
    for m in can can-raw can-dev vcan; do
        f=$(ls /lib/sb/can/$m.ko* 2>/dev/null | head -n 1)
        insmod "$f" 2>/tmp/insmod.err || {
            cat /tmp/insmod.err
            echo "FAIL: insmod $m"
            finish 2
        }
    done
    ip link add dev vcan0 type vcan && ip link set vcan0 up || { echo "FAIL: vcan0"; finish 2; }
    ip link set lo up
fi
grep -q " /sys/kernel/config " /proc/mounts || mount -t configfs none /sys/kernel/config

# Line layout. Unit cases: outputs and inputs of gpio_vm_test.c.
# e2e: the map below (bumpers active-low: pulled up = released).
if [ "$case" = e2e ] || [ "$case" = e2e_can ]; then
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
    motors=""
    if [ "$case" = e2e_can ]; then
        slambase-drive-sim --can vcan0 --node 1 >/tmp/drive1.log 2>&1 &
        d1=$!
        slambase-drive-sim --can vcan0 --node 2 >/tmp/drive2.log 2>&1 &
        d2=$!
        sleep 0.2
        # cpr/circ matching the firmware's default 156.4945 um per count
        # (settings.c), so basectl's mm are the drives' travel
        motors="--motors can:vcan0,nodes=1:2,invert=r,cpr=4096,circ=641.002"
    fi
    # shellcheck disable=SC2086
    slambase-sim --link /tmp/base --gpio chip:sb-robot,map=/tmp/sb.map $motors --quiet >/tmp/sim.log 2>&1 &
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
    if [ "$case" = e2e_can ]; then
        # the drives come online through NMT + SDO configuration
        n=0
        while [ $n -lt 50 ] && $B health 2>&1 | grep -qiE 'controller_down|offline|motor_alarm'; do
            sleep 0.2
            n=$((n + 1))
        done
        $B health 2>&1 | sed 's/^/  health: /'
        $B motor 2>&1 | sed 's/^/  motor: /'
    fi
    # control run: forward motion happens without the bumper
    l0=$($B motor | field left_mm)
    r0=$($B motor | field right_mm)
    $B drive 0.2 0 --for 1 >/dev/null
    l1=$($B motor | field left_mm)
    r1=$($B motor | field right_mm)
    check "drive 0.2 0 without bumper moves the left wheel: $l0 -> $l1 mm" [ $((l1 - l0)) -gt 50 ]
    if [ "$case" = e2e_can ]; then
        check "drive 0.2 0 without bumper moves the right wheel (CAN node 2): $r0 -> $r1 mm" [ $((r1 - r0)) -gt 50 ]
    fi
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
    if [ "$case" = e2e_can ]; then
        r2=$($B motor | field right_mm)
        check "drive -0.1 0 with bumper reverses the right wheel: $r1 -> $r2 mm" [ $((r2 - r1)) -lt -20 ]
    fi
    # release: inhibit ends after the hold time, forward again
    pull 0 pull-up
    sleep 0.6
    t=$($B bumpers | field triggered)
    check "bumper released again: triggered '$t'" [ "$t" = "(none)" ]
    if [ "$case" = e2e_can ]; then
        # can_provider_attach() replaces the enable member: the drives are
        # enabled over CANopen, the gpio enable line is not driven
        echo "  info: motor enable line value $(cat $SIM/sim_gpio3/value) (CAN motors)"
    else
        check "motor enable line is driven (value $(cat $SIM/sim_gpio3/value))" [ "$(cat $SIM/sim_gpio3/value)" = 1 ]
    fi
    kill $simpid
    wait $simpid 2>/dev/null
    if [ "$case" = e2e_can ]; then
        sed 's/^/  sim: /' /tmp/sim.log
        kill $d1 $d2
        wait $d1 $d2 2>/dev/null
        for f in /tmp/drive1.log /tmp/drive2.log; do sed "s#^#  $f: #" $f; done
    fi
    echo "$([ $fails = 0 ] && echo PASS || echo FAIL): $case, $fails failure(s)"
    [ $fails = 0 ]
}

case $case in
e2e | e2e_can) e2e ;;
*) gpio_vm_test "$case" sb-robot "$SIM" ;;
esac
rc=$?
dmesg | grep -E 'WARNING|BUG|Oops' && { echo "FAIL: kernel warnings"; rc=3; }
finish $rc
