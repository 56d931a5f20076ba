#!/usr/bin/env bash
# run-vm.sh: boot Debian's kernel under QEMU (TCG) with a test payload and
# decide pass/fail from the serial console.
#
# Usage: run-vm.sh --payload SCRIPT --out-dir DIR [options]
#   --payload SCRIPT     shell script run by the guest's busybox sh (see README.md)
#   --out-dir DIR        results: DIR/serial.log, DIR/guest/ (the guest's /out)
#   --bin PATH[:NAME]    executable for /opt/rlg/bin (repeatable; shared
#                        libraries come along)
#   --file SRC[:DEST]    input file or folder for /opt/rlg/in (repeatable)
#   --module NAME        extra kernel module (repeatable)
#   --env NAME=VALUE     exported to the payload (repeatable)
#   --cache DIR          kernel cache (default: $RLG_VM_CACHE or build/vm-cache)
#   --kernel-dir KDIR    use this fetch-kernel.sh folder, do not fetch
#   --timeout S          wall-clock limit of the whole VM run (default 300)
#   --mem MB             guest memory (default 512; raised to what the initramfs
#                        needs: twice its size, while the guest unpacks it, plus
#                        384 MB to run in)
#   --disk-mb MB         size of the results disk (default 256)
# Exit status: the payload's (0 = pass); 124 when the VM hit the timeout;
# 3 when the guest's setup failed or its markers are missing.
set -euo pipefail

here=$(cd "$(dirname "$0")" && pwd)
die() { echo "run-vm: error: $*" >&2; exit 3; }

payload= out_dir= cache= kdir= timeout_s=300 mem=512 disk_mb=256
pass=()
while [ $# -gt 0 ]; do
  case $1 in
    --payload) payload=$2; shift 2 ;;
    --out-dir) out_dir=$2; shift 2 ;;
    --bin|--file|--module|--env) pass+=("$1" "$2"); shift 2 ;;
    --cache) cache=$2; shift 2 ;;
    --kernel-dir) kdir=$2; shift 2 ;;
    --timeout) timeout_s=$2; shift 2 ;;
    --mem) mem=$2; shift 2 ;;
    --disk-mb) disk_mb=$2; shift 2 ;;
    -h|--help) sed -n '2,21p' "$0"; exit 0 ;;
    *) die "unknown argument '$1' (see --help)" ;;
  esac
done
[ -n "$payload" ] || die "--payload is required"
[ -n "$out_dir" ] || die "--out-dir is required"
case $timeout_s in ''|*[!0-9]*) die "--timeout '$timeout_s' is not a whole number of seconds" ;; esac
case $mem in ''|*[!0-9]*) die "--mem '$mem' is not a whole number of MB" ;; esac
command -v qemu-system-x86_64 >/dev/null || die "qemu-system-x86_64 is not installed (Debian package qemu-system-x86)"

now() { date +%s.%N; }
elapsed() { awk -v a="$1" -v b="$(now)" 'BEGIN { printf "%.1f", b - a }'; }
t0=$(now)

if [ -z "$kdir" ]; then
  kdir=$("$here/fetch-kernel.sh" ${cache:+--cache "$cache"} --quiet | tail -n1) || die "fetch-kernel.sh failed"
fi
t_fetch=$(elapsed "$t0")

mkdir -p "$out_dir"
out_dir=$(cd "$out_dir" && pwd)
rm -rf "$out_dir/guest" "$out_dir/serial.log" "$out_dir/initramfs.cpio" "$out_dir/results.img"
mkdir -p "$out_dir/guest"
token=$(od -An -N6 -tx1 /dev/urandom | tr -d ' \n')
# The guest kills the payload 15 s before the outer limit so that its
# results and logs still reach the disk.
inner=$((timeout_s > 30 ? timeout_s - 15 : 0))
t1=$(now)
"$here/mkinitramfs.sh" --kernel-dir "$kdir" --out "$out_dir/initramfs.cpio" --payload "$payload" \
  --token "$token" --payload-timeout "$inner" "${pass[@]}" || die "mkinitramfs.sh failed"
t_initramfs=$(elapsed "$t1")
truncate -s "${disk_mb}M" "$out_dir/results.img"
# The guest holds the archive and the files unpacked from it at once; short of
# that memory it reports "Initramfs unpacking failed: write error" and boots
# without the files (the ASan binaries of the debug preset made 176 MB).
initramfs_mb=$(( ($(stat -c %s "$out_dir/initramfs.cpio") + 1048575) / 1048576 ))
needed_mb=$((2 * initramfs_mb + 384))
if [ "$mem" -lt "$needed_mb" ]; then
  echo "run-vm: guest memory ${needed_mb} MB for a ${initramfs_mb} MB initramfs (asked: ${mem} MB)" >&2
  mem=$needed_mb
fi

kernel=$kdir/vmlinux
[ -f "$kernel" ] || kernel=$kdir/vmlinuz
log=$out_dir/serial.log
t2=$(now)
set +e
timeout -k 5 "$timeout_s" qemu-system-x86_64 \
  -accel tcg -cpu max -m "${mem}M" -smp 1 \
  -nodefaults -display none -monitor none -no-reboot -serial "file:$log" \
  -kernel "$kernel" -initrd "$out_dir/initramfs.cpio" \
  -append "console=ttyS0 panic=-1 quiet" \
  -drive "file=$out_dir/results.img,format=raw,if=virtio" </dev/null
qemu_rc=$?
set -e
t_vm=$(elapsed "$t2")

marker() { tr -d '\r' <"$log" | sed -n "s/^RLG-VM $token $1 *//p" | tail -n1; }
booted=$(marker BOOTED); ready=$(marker READY)
exit_line=$(marker PAYLOAD-EXIT); written=$(marker OUT-WRITTEN); setup_failed=$(marker SETUP-FAILED)
if [ -n "$written" ]; then
  tar -x -f "$out_dir/results.img" -C "$out_dir/guest" 2>/dev/null ||
    echo "run-vm: warning: the results disk holds no readable tar" >&2
fi
rm -f "$out_dir/results.img"

show_log() { echo "----- serial log ($log) -----" >&2; tr -d '\r' <"$log" | tail -n 200 >&2; echo "-----" >&2; }
# Times inside the guest come from /proc/uptime in the markers.
payload_rc=${exit_line%% *}
guest_times="boot ${booted:-?} s, ready ${ready%% *} s, payload end ${exit_line#* } s (guest uptime)"
echo "run-vm: fetch ${t_fetch} s, initramfs ${t_initramfs} s, VM ${t_vm} s; $guest_times; total $(elapsed "$t0") s" >&2
if [ $qemu_rc = 124 ] || [ $qemu_rc = 137 ]; then
  show_log; echo "run-vm: FAIL: the VM did not finish within ${timeout_s} s" >&2; exit 124
fi
if [ -n "$setup_failed" ]; then show_log; echo "run-vm: FAIL: guest setup: $setup_failed" >&2; exit 3; fi
if [ -z "$exit_line" ]; then
  show_log; echo "run-vm: FAIL: no payload exit marker (qemu exit status $qemu_rc)" >&2; exit 3
fi
if [ "$payload_rc" != 0 ]; then
  show_log; echo "run-vm: FAIL: payload exit status $payload_rc" >&2
  [ "$payload_rc" -ge 1 ] && [ "$payload_rc" -le 125 ] 2>/dev/null && exit "$payload_rc"
  exit 1
fi
[ -n "$written" ] || { show_log; echo "run-vm: FAIL: the guest did not write its results" >&2; exit 3; }
echo "run-vm: PASS (results in $out_dir/guest)" >&2
