#!/bin/sh
# SPDX-License-Identifier: MIT
# Fetches (once) Debian's kernel image .deb and extracts what the CAN VM
# tests need into CACHE/<kver>/: vmlinux (uncompressed, PVH-bootable) and the
# can, can-raw, can-dev and vcan modules. Exit 0 = ready, 77 = skipped
# (no apt-get / archive), 1 = failure. SB_VM_KVER pins the kernel ABI.
# SB_REQUIRE_VM=1 turns a skip into a failure.
set -u
cache=${1:?usage: prepare.sh CACHE_DIR}
skip() {
    echo "SKIP: $*"
    if [ "${SB_REQUIRE_VM:-0}" = 1 ]; then exit 1; fi
    exit 77
}
mkdir -p "$cache/debs" || exit 1
cache=$(cd "$cache" && pwd)
kver=${SB_VM_KVER:-}
if [ -z "$kver" ]; then
    if [ -f "$cache/current" ]; then
        kver=$(cat "$cache/current")
    else
        command -v apt-cache >/dev/null 2>&1 || skip "apt-cache not found (not Debian?)"
        kver=$(apt-cache depends linux-image-amd64 2>/dev/null |
               sed -n 's/.*Depends: linux-image-\([0-9][^ ]*-amd64\)$/\1/p' | head -1)
        [ -n "$kver" ] || skip "cannot resolve linux-image-amd64 (apt-get update?)"
    fi
fi
out="$cache/$kver"
if [ -f "$out/ready" ]; then
    echo "$kver" > "$cache/current"
    echo "vm kernel $kver ready in $out"
    exit 0
fi
command -v apt-get >/dev/null 2>&1 || skip "apt-get not found"
command -v xz >/dev/null 2>&1 || skip "xz not found (apt-get install xz-utils)"
deb=$(ls "$cache/debs"/linux-image-"$kver"_*.deb 2>/dev/null | grep -v dbg | head -1)
if [ -z "$deb" ]; then
    (cd "$cache/debs" && apt-get download "linux-image-$kver" >/dev/null 2>&1) ||
        skip "apt-get download linux-image-$kver failed (network or archive)"
    deb=$(ls "$cache/debs"/linux-image-"$kver"_*.deb 2>/dev/null | grep -v dbg | head -1)
    [ -n "$deb" ] || skip "linux-image-$kver .deb not found after download"
fi
tmp="$cache/tmp.$$"
rm -rf "$tmp" && mkdir -p "$tmp" || exit 1
trap 'rm -rf "$tmp"' EXIT
dpkg-deb --fsys-tarfile "$deb" | tar -x -C "$tmp" --wildcards \
    "./boot/vmlinuz-$kver" "./lib/modules/$kver/kernel/net/can/*" \
    "./lib/modules/$kver/kernel/drivers/net/can/*" || { echo "FAIL: unpack $deb"; exit 1; }
vmlinuz="$tmp/boot/vmlinuz-$kver"
off=$(LC_ALL=C grep -obUaP '\xfd7zXZ\x00' "$vmlinuz" | head -1 | cut -d: -f1)
[ -n "$off" ] || { echo "FAIL: no xz stream in $vmlinuz"; exit 1; }
mkdir -p "$out/modules" || exit 1
tail -c +$((off + 1)) "$vmlinuz" | xz -dc --single-stream > "$out/vmlinux" 2>/dev/null
[ -s "$out/vmlinux" ] || { echo "FAIL: vmlinux extraction"; exit 1; }
for m in can can-raw can-dev vcan; do
    f=$(find "$tmp/lib/modules/$kver" -name "$m.ko*" | head -1)
    [ -n "$f" ] || { echo "FAIL: module $m not in $deb"; exit 1; }
    cp "$f" "$out/modules/" || exit 1
done
touch "$out/ready"
echo "$kver" > "$cache/current"
echo "vm kernel $kver ready in $out"
