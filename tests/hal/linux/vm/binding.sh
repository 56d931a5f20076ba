# VM payload (busybox sh) of vm_gyrod_binding: rlg-gyrod on real kernel
# interfaces (gpio-sim DRDY through libgpiod 1 and 2, the CUSE spidev
# emulator, vcan0 classic and FD). Each run leaves its log, exit status,
# records and bus log in $RLG_OUT; check_binding.py judges them on the host.
set -e
. /opt/rlg/lib.sh
cap="$RLG_IN/capture/capture.json"
common="--gpio-chip $GPIO_SIM_CHIP --gpio-line ${RLG_DRDY_LINE:-0} --stats-interval 1"

# run NAME EMULATOR-ARGS -- GYROD-PROGRAM ARGS: one daemon run to the end of
# the data, with candump -L on vcan0 alongside.
run() {
  name=$1; shift
  emu=""
  while [ "$1" != "--" ]; do emu="$emu $1"; shift; done
  shift
  rlg_start_adc_emu --capture "$cap" --done-file "/tmp/$name.done" $emu
  "$RLG_BIN/candump" -L vcan0 > "$RLG_OUT/$name.bus.log" & dump=$!
  start_canlog "$name"
  set +e
  "$RLG_BIN/$@" $common --exit-at-end --records "$RLG_OUT/$name.csv" 2> "$RLG_OUT/$name.log"
  echo $? > "$RLG_OUT/$name.rc"
  set -e
  sleep 0.2
  rlg_stop $dump || true
  stop_canlog "$name"
  rlg_stop $RLG_EMU_PID || true
}

# rlg-canlog on vcan0 beside the daemon: the end of the chain, the program
# a navigation engineer runs (records CSV, summary JSON, its candump copy).
start_canlog() {
  "$RLG_BIN/rlg-canlog" -i vcan0 -q -o "$RLG_OUT/$1.canlog.csv" --summary "$RLG_OUT/$1.canlog.json" \
      --candump-out "$RLG_OUT/$1.canlog.log" > "$RLG_OUT/$1.canlog.txt" 2>&1 & canlog=$!
  sleep 0.3
}
stop_canlog() {
  set +e
  rlg_stop $canlog 10
  echo $? > "$RLG_OUT/$1.canlog.rc"
  set -e
}

# 1. libgpiod 1, classic frames, clean: bit-exact.
run v1_classic -- rlg-gyrod -i vcan0 --can-classic
# 2. libgpiod 2, CAN FD, clean: bit-exact.
ip link set vcan0 down; ip link set vcan0 mtu 72; ip link set vcan0 up
run v2_fd -- rlg-gyrod-gpiod2 -i vcan0 --can-fd
# 3. FIFO overrun (3 blocks at frame 150) and a CRC error (frame 300).
run faults --drop 150:3 --corrupt-crc 300 -- rlg-gyrod -i vcan0 --can-classic
# 3b. vcan0 taken down for 1 s and up again while the daemon and rlg-canlog
# run; before that, rlg-canlog pushes a calibration and queries the status
# through the bus (the commands and their ACKs on the real kernel path).
printf '{"a_q40": 152000000, "b_q40": -87000000}\n' > /tmp/cal.json
rlg_start_adc_emu --capture "$cap" --done-file /tmp/down.done
start_canlog down
# The commands wait for the daemon to say it is running (its log): a sanitizer
# build under TCG gets there seconds after the 0.8 s a release build needs, and
# answers as slowly (the ACK timeout only bounds a failure). set +e: a refused command
# still leaves its exit status and the outage still comes.
( set +e
  sleep 0.8
  i=0; while ! grep -q '^<5>running:' "$RLG_OUT/down.log" 2>/dev/null && [ $i -lt 1200 ]; do sleep 0.1; i=$((i + 1)); done
  "$RLG_BIN/rlg-canlog" -i vcan0 --set-calibration /tmp/cal.json --query-status --ack-timeout 60 \
      > "$RLG_OUT/cmd.txt" 2>&1; echo $? > "$RLG_OUT/cmd.rc"
  sleep 0.2; ip link set vcan0 down; sleep 1; ip link set vcan0 up ) & outage=$!
set +e
"$RLG_BIN/rlg-gyrod" -i vcan0 --can-classic $common --exit-at-end --records "$RLG_OUT/down.csv" 2> "$RLG_OUT/down.log"
echo $? > "$RLG_OUT/down.rc"
wait $outage
set -e
sleep 0.2
stop_canlog down
rlg_stop $RLG_EMU_PID || true
# 4. vcan0 deleted and created again while running (no candump: it exits on ENETDOWN).
rlg_start_adc_emu --capture "$cap" --done-file /tmp/gone.done
( sleep 1.5; ip link del vcan0; sleep 0.5; ip link add dev vcan0 type vcan; ip link set vcan0 up ) &
set +e
"$RLG_BIN/rlg-gyrod-gpiod2" -i vcan0 $common --exit-at-end 2> "$RLG_OUT/gone.log"; echo $? > "$RLG_OUT/gone.rc"
set -e
rlg_stop $RLG_EMU_PID || true
# 5. CAN FD asked of a classic-MTU interface: refused (exit 3).
ip link set vcan0 down; ip link set vcan0 mtu 16; ip link set vcan0 up
rlg_start_adc_emu --capture "$cap" --done-file /tmp/mtu.done
set +e
"$RLG_BIN/rlg-gyrod" -i vcan0 --can-fd $common 2> "$RLG_OUT/mtu.log"; echo $? > "$RLG_OUT/mtu.rc"
# 6. A line the chip does not have, through each libgpiod (exit 3).
"$RLG_BIN/rlg-gyrod" -i vcan0 --gpio-chip "$GPIO_SIM_CHIP" --gpio-line 99 2> "$RLG_OUT/line_v1.log"; echo $? > "$RLG_OUT/line_v1.rc"
"$RLG_BIN/rlg-gyrod-gpiod2" -i vcan0 --gpio-chip rlg-sim --gpio-line 99 2> "$RLG_OUT/line_v2.log"; echo $? > "$RLG_OUT/line_v2.rc"
# 7. SIGTERM while vcan0 is down: stops after the flush timeout, exit 0.
"$RLG_BIN/rlg-gyrod" -i vcan0 $common 2> "$RLG_OUT/sigterm.log" & g=$!
sleep 1; ip link set vcan0 down; sleep 0.5
rlg_stop $g; echo $? > "$RLG_OUT/sigterm.rc"
set -e
ip link set vcan0 up
rlg_stop $RLG_EMU_PID || true
exit 0
