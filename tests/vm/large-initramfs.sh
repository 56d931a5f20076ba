# VM payload (busybox sh) of robust.vm_guest_holds_a_large_initramfs: a 180 MB input (more than the debug
# preset's ASan binaries made, 176 MB) came through the initramfs whole. The 512 MB guest of before said
# "Initramfs unpacking failed: write error" and went on without it.
set -e
cd "$RLG_IN/big"
sha256sum -c big.sha256
echo "guest memory: $(grep MemTotal /proc/meminfo)"
