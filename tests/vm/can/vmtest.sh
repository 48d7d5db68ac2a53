#!/bin/sh
# SPDX-License-Identifier: MIT
# Boots Debian's kernel (prepared by prepare.sh) under qemu-system-x86_64
# with a busybox initramfs holding the CAN modules, the given static
# binaries and a guest test script, and reports the script's exit code.
#   vmtest.sh --cache DIR --script GUEST.sh [--lib LIB.sh] [--bin FILE]... [--name NAME]
# The guest script (after LIB.sh, concatenated) runs as /test.sh with vcan0 up and the binaries in /bin;
# init prints "VMTEST-RESULT: N" and powers off. Exit: the guest's code,
# 77 = skipped (no qemu / busybox / kernel), 1 = VM failure or timeout.
# Env: SB_REQUIRE_VM=1 turns a skip into a failure; SB_VM_ACCEL=tcg|kvm;
# SB_VM_TIMEOUT (s, default 240 TCG / 30 KVM); SB_VM_ICOUNT (../vm_clock.sh); SB_VM_KEEP=1 keeps the tmp dir.
set -u
here=$(cd "$(dirname "$0")" && pwd)
cache= script= name=vmtest bins= lib=
while [ $# -gt 0 ]; do
    case "$1" in
    --cache) cache=$2; shift 2 ;;
    --script) script=$2; shift 2 ;;
    --bin) bins="$bins $2"; shift 2 ;;
    --lib) lib=$2; shift 2 ;;
    --name) name=$2; shift 2 ;;
    *) echo "vmtest.sh: unknown argument $1" >&2; exit 2 ;;
    esac
done
skip() {
    echo "SKIP: $*"
    if [ "${SB_REQUIRE_VM:-0}" = 1 ]; then echo "FAIL: SB_REQUIRE_VM=1"; exit 1; fi
    exit 77
}
[ -n "$cache" ] && [ -n "$script" ] || { echo "usage: vmtest.sh --cache DIR --script F" >&2; exit 2; }
qemu=$(command -v qemu-system-x86_64) || skip "qemu-system-x86_64 not found (apt-get install qemu-system-x86)"
bb=${SB_VM_BUSYBOX:-/bin/busybox}
if [ ! -x "$bb" ] || ! file -L "$bb" 2>/dev/null | grep -q 'statically linked'; then
    # "file" may be missing: fall back to ldd's verdict
    if ! { [ -x "$bb" ] && ldd "$bb" 2>&1 | grep -q 'not a dynamic'; }; then
        skip "static $bb not found (apt-get install busybox-static)"
    fi
fi
[ -f "$cache/current" ] || skip "no prepared kernel in $cache (tests/vm/can/prepare.sh: apt-get download failed?)"
kver=$(cat "$cache/current")
kdir="$cache/$kver"
[ -f "$kdir/ready" ] || skip "no prepared kernel in $kdir"
for b in $bins; do
    [ -x "$b" ] || { echo "FAIL: binary $b missing"; exit 1; }
done

mkdir -p "$cache/tmp"
find "$cache/tmp" -mindepth 1 -maxdepth 1 -mmin +60 -exec rm -rf {} + 2>/dev/null
work=$(mktemp -d "$cache/tmp/$name.XXXXXX") || exit 1
[ "${SB_VM_KEEP:-0}" = 1 ] || trap 'rm -rf "$work"' EXIT
root="$work/root"
mkdir -p "$root/bin" "$root/modules" "$root/proc" "$root/sys" "$root/dev" "$root/tmp" || exit 1
cp "$bb" "$root/bin/busybox"
for b in $bins; do cp "$b" "$root/bin/"; done
cp "$kdir"/modules/*.ko* "$root/modules/"
{ [ -z "$lib" ] || cat "$lib"; cat "$script"; } > "$root/test.sh"
cat > "$root/init" <<'INIT'
#!/bin/busybox sh
/bin/busybox --install -s /bin
export PATH=/bin
mount -t proc proc /proc
mount -t sysfs sys /sys
mount -t devtmpfs dev /dev 2>/dev/null
mount -t tmpfs tmp /tmp
for m in can can-raw can-dev vcan; do
    insmod /modules/$m.ko 2>/dev/null || insmod /modules/$m.ko.xz || echo "VMTEST: insmod $m failed"
done
ip link add dev vcan0 type vcan && ip link set vcan0 up
ip link set lo up
echo "VMTEST: kernel $(uname -r), uptime $(cut -d' ' -f1 /proc/uptime)s"
sh /test.sh
rc=$?
echo "VMTEST: done at uptime $(cut -d' ' -f1 /proc/uptime)s"
echo "VMTEST-RESULT: $rc"
# isa-debug-exit (qemu exits with rc*2+1) through /dev/port, else reboot
# (-no-reboot turns it into an exit); microvm without ACPI cannot power off.
printf '\\001' | dd of=/dev/port bs=1 seek=244 count=1 2>/dev/null
reboot -f
INIT
chmod +x "$root/init" "$root/test.sh"
(cd "$root" && find . | "$bb" cpio -o -H newc 2>/dev/null) > "$work/initrd.cpio" ||
    { echo "FAIL: cpio"; exit 1; }

accel=${SB_VM_ACCEL:-}
if [ -z "$accel" ]; then
    accel=tcg
    if [ -r /dev/kvm ] && [ -w /dev/kvm ] && grep -qwE 'vmx|svm' /proc/cpuinfo; then accel=kvm; fi
fi
# shellcheck source=tests/vm/vm_clock.sh
. "$here/../vm_clock.sh"
boot() { # $1 = accel
    to=${SB_VM_TIMEOUT:-}
    # a hang guard only: the guest's timers run on its own clock
    [ -n "$to" ] || { [ "$1" = kvm ] && to=30 || to=240; }
    cpu=
    [ "$1" = kvm ] && cpu="-cpu host"
    [ "$1" = tcg ] && cpu="$(vm_clock_opts tcg)"
    # shellcheck disable=SC2086
    timeout -k 5 "$to" "$qemu" -accel "$1" $cpu -M microvm,acpi=off -m 256M -smp 1 \
        -nodefaults -no-user-config -display none -serial stdio -no-reboot \
        -kernel "$kdir/vmlinux" -initrd "$work/initrd.cpio" \
        -device isa-debug-exit,iobase=0xf4,iosize=0x04 \
        -append 'console=ttyS0 quiet panic=-1 reboot=t' > "$work/console.log" 2>&1 < /dev/null
    echo $? > "$work/qemu.rc"
}
t0=$(date +%s.%N)
boot "$accel"
if [ "$accel" = kvm ] && ! grep -q '^VMTEST:' "$work/console.log"; then
    echo "vmtest: KVM did not reach /init; console tail:"; tail -n 5 "$work/console.log"
    echo "vmtest: retrying with TCG"
    accel=tcg
    boot tcg
fi
t1=$(date +%s.%N)
tr -d '\r' < "$work/console.log" | grep -v -E -e '^$' -e '^\[ *[0-9.]+\] (ACPI BIOS Error|PCI: Fatal|reboot: )'
wall=$(awk "BEGIN{printf \"%.2f\", $t1 - $t0}")
res=$(tr -d '\r' < "$work/console.log" | sed -n 's/^VMTEST-RESULT: \([0-9][0-9]*\)$/\1/p' | tail -1)
qrc=$(cat "$work/qemu.rc")
if [ -z "$res" ]; then
    if [ "$qrc" = 124 ] || [ "$qrc" = 137 ]; then
        echo "FAIL: VM timed out ($accel, ${wall}s)"
    else
        echo "FAIL: VM ended without a result (qemu rc $qrc, $accel, ${wall}s)"
    fi
    exit 1
fi
clk=$(vm_clock_note "$accel")
echo "vmtest $name: guest result $res ($accel, ${wall}s wall; $clk)"
[ "$res" = 0 ] || { echo "FAIL: guest tests returned $res"; exit "$res"; }
exit 0
