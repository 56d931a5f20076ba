#!/usr/bin/env bash
# mkinitramfs.sh: the initramfs of a VM test (busybox, kernel modules, the
# caller's binaries with their shared libraries, input files and a payload).
#
# Usage: mkinitramfs.sh --kernel-dir KDIR --out FILE.cpio --payload SCRIPT
#                       [--bin PATH[:NAME]]... [--file SRC[:DEST]]...
#                       [--module NAME]... [--env NAME=VALUE]... [--token T]
#                       [--payload-timeout S]
#   KDIR      a folder printed by fetch-kernel.sh
#   --bin     an executable, copied to /opt/rlg/bin/NAME (default: its file
#             name) with every shared library ldd lists (static ones alone);
#             an ELF file goes in without its debug information (objcopy
#             --strip-debug: an ASan build's rlg-gyrod is 43 MB with it, 30
#             without; the symbol table stays for the sanitizers' reports)
#   --file    a file or folder, copied to /opt/rlg/in/DEST (default: its name)
#   --module  a kernel module to load after the standard ones (with its
#             dependencies, in modprobe order)
#   --env     exported to the payload
# The guest's /init is tests/vm/guest-init.sh, payload helpers are in
# /opt/rlg/lib.sh (guest-lib.sh); README.md says what the guest sets up.
set -euo pipefail

here=$(cd "$(dirname "$0")" && pwd)
die() { echo "mkinitramfs: error: $*" >&2; exit 1; }

kdir= out= payload= token=none payload_timeout=0
bins=() files=() extra_modules=() envs=()
while [ $# -gt 0 ]; do
  case $1 in
    --kernel-dir) kdir=$2; shift 2 ;;
    --out) out=$2; shift 2 ;;
    --payload) payload=$2; shift 2 ;;
    --bin) bins+=("$2"); shift 2 ;;
    --file) files+=("$2"); shift 2 ;;
    --module) extra_modules+=("$2"); shift 2 ;;
    --env) envs+=("$2"); shift 2 ;;
    --token) token=$2; shift 2 ;;
    --payload-timeout) payload_timeout=$2; shift 2 ;;
    -h|--help) sed -n '2,17p' "$0"; exit 0 ;;
    *) die "unknown argument '$1' (see --help)" ;;
  esac
done
[ -n "$kdir" ] && [ -f "$kdir/.complete" ] || die "--kernel-dir '$kdir' is not a complete fetch-kernel.sh folder"
[ -n "$out" ] || die "--out is required"
[ -n "$payload" ] && [ -f "$payload" ] || die "--payload '$payload' is not a file"
busybox=$(command -v busybox) || die "busybox is not installed (Debian package busybox-static)"
ldd "$busybox" >/dev/null 2>&1 && die "$busybox is dynamically linked: install busybox-static"
for tool in cpio modprobe ldd objcopy readelf; do command -v $tool >/dev/null || die "'$tool' is not installed"; done

abi=$(cat "$kdir/abi")
root=$(mktemp -d "${TMPDIR:-/tmp}/rlg-initramfs.XXXXXX")
trap 'rm -rf "$root"' EXIT
mkdir -p "$root"/{bin,dev,proc,sys,tmp,etc,out,lib/modules,opt/rlg/bin,opt/rlg/in}
cp "$busybox" "$root/bin/busybox"
cp "$here/guest-init.sh" "$root/init"
chmod 755 "$root/init"
cp "$payload" "$root/opt/rlg/payload.sh"
cp "$here/guest-lib.sh" "$root/opt/rlg/lib.sh"

# Modules: the standard set, then the caller's, each with its dependencies in
# the order modprobe would load them; a module already listed is skipped.
modules=(vcan can-raw gpio-sim fuse cuse virtio_pci virtio_blk "${extra_modules[@]}")
: >"$root/etc/rlg-modules"
declare -A seen=()
for m in "${modules[@]}"; do
  deps=$(modprobe -d "$kdir/root" -S "$abi" --show-depends "$m" 2>&1) ||
    die "module '$m' is not in the $abi kernel: $deps"
  while read -r kind path _; do
    [ "$kind" = insmod ] || continue
    name=$(basename "$path")
    [ -n "${seen[$name]:-}" ] && continue
    seen[$name]=1
    cp "$path" "$root/lib/modules/$name"
    echo "$name" >>"$root/etc/rlg-modules"
  done <<<"$deps"
done

# Binaries and the shared libraries they need, at the paths ldd names.
copy_lib() {
  local lib=$1
  [ -e "$root$lib" ] && return 0
  mkdir -p "$root$(dirname "$lib")"
  cp -L "$lib" "$root$lib"
}
for spec in "${bins[@]}"; do
  src=${spec%%:*}
  name=$(basename "$src")
  [ "$spec" != "$src" ] && name=${spec#*:}
  [ -f "$src" ] && [ -x "$src" ] || die "--bin '$src' is not an executable file"
  cp "$src" "$root/opt/rlg/bin/$name"
  if readelf -h "$src" >/dev/null 2>&1; then
    objcopy --strip-debug "$root/opt/rlg/bin/$name" || die "objcopy --strip-debug $src failed"
  fi
  if ldd_out=$(ldd "$src" 2>&1); then
    while read -r line; do
      case $line in
        *"=> not found"*) die "$src needs a library that is not installed: $line" ;;
        *"=> /"*) lib=${line#*=> }; copy_lib "${lib%% (*}" ;;
        /*) copy_lib "${line%% (*}" ;;
      esac
    done <<<"$ldd_out"
  fi
done

for spec in "${files[@]}"; do
  src=${spec%%:*}
  dest=$(basename "$src")
  [ "$spec" != "$src" ] && dest=${spec#*:}
  [ -e "$src" ] || die "--file '$src' does not exist"
  mkdir -p "$(dirname "$root/opt/rlg/in/$dest")"
  cp -a "$src" "$root/opt/rlg/in/$dest"
done

{
  echo "RLG_VM_TOKEN='$token'"
  echo "RLG_VM_PAYLOAD_TIMEOUT='$payload_timeout'"
  for e in "${envs[@]}"; do
    case $e in
      [A-Za-z_]*=*) printf "export %s=%q\n" "${e%%=*}" "${e#*=}" ;;
      *) die "--env '$e' is not NAME=VALUE" ;;
    esac
  done
} >"$root/etc/rlg-env"

mkdir -p "$(dirname "$out")"
# Uncompressed: decompressing in the guest costs more under TCG than reading.
(cd "$root" && find . -print0 | LC_ALL=C sort -z | cpio --null -o -H newc --quiet) >"$out"
