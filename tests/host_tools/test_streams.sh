#!/bin/sh
# Stream and two-thread checks of the programs, one case per call (CMake
# registers each as a test; the PASS_REGULAR_EXPRESSION there holds the
# figures asserted on top of the exit status).
#
# usage: test_streams.sh CASE BIN_DIR OUT_DIR    (BIN_DIR holds rlg-sim, rlg-run, rlg-paper)
set -eu
case_name=$1
bin=$2
out=$3
cd "$out"
run_opts="--fs 2000000 --bits 14 --dither-frequency 359 -r 100 -q"

case "$case_name" in
  bytes)  # rlg-sim --out -: the bytes of capture.bin on stdout and nothing else; the sidecar names the stream
    rm -rf bytes_meta
    "$bin/rlg-sim" -d 3 --out - --meta bytes_meta -q | cmp - capture/capture.bin
    test ! -e bytes_meta/capture.bin
    grep -q '"data_stream": "stdout"' bytes_meta/capture.json
    grep -q '"sample_pairs": 6000000' bytes_meta/capture.json
    echo "stdout holds capture.bin's $(wc -c < capture/capture.bin) bytes"
    ;;
  pipe)  # rlg-sim's samples through a pipe, nothing on disk: the records of the same capture's file
    rm -rf pipe_meta
    "$bin/rlg-sim" -d 3 --out - --meta pipe_meta -q | "$bin/rlg-run" --raw - $run_opts -o pipe.csv
    "$bin/rlg-run" --raw capture/capture.bin $run_opts -o file.csv
    grep -v '^#' pipe.csv > pipe.data
    grep -v '^#' file.csv > file.data
    cmp pipe.data file.data
    test ! -e pipe_meta/capture.bin
    grep -q '"data_stream": "stdout"' pipe_meta/capture.json
    grep -q '"sample_pairs": 6000000' pipe_meta/capture.json
    echo "identical: $(wc -l < pipe.data) record lines"
    ;;
  cut)  # 5000518 pairs (mid-block) and 3 bytes of a partial pair: a prefix of the full run's records
    head -c 20002075 capture/capture.bin | "$bin/rlg-run" --raw - $run_opts -o cut.csv
    "$bin/rlg-run" --raw capture/capture.bin $run_opts -o full.csv
    grep -v '^#' cut.csv > cut.data
    grep -v '^#' full.csv > full.data
    n=$(wc -l < cut.data)
    head -n "$n" full.data | cmp - cut.data
    echo "prefix of the full run: $n record lines"
    ;;
  fifo)
    rm -f adc.fifo
    mkfifo adc.fifo
    cat capture/capture.bin > adc.fifo &
    "$bin/rlg-run" --raw adc.fifo $run_opts -o fifo.csv
    wait
    rm -f adc.fifo
    ;;
  bad_code)
    set +e
    cat capture/capture.bin | "$bin/rlg-run" --raw - --fs 2000000 --bits 12 --dither-frequency 359 -q -o bad.csv
    echo "exit $?"
    ;;
  epipe)  # the reader of rlg-sim's stdout goes away: a message and exit 1, not a death by SIGPIPE (141); the
          # sidecar and truth of the pairs the pipe took are kept
    rm -rf epipe_meta
    { set +e; "$bin/rlg-sim" -d 10 --out - --meta epipe_meta -q 2> epipe.err; echo $? > epipe.rc; } | head -c 1000 > /dev/null
    cat epipe.err
    said=$(sed -n 's/.*(broken pipe) after \([0-9]*\) sample pairs.*/\1/p' epipe.err)
    kept=$(sed -n 's/.*"sample_pairs": \([0-9]*\).*/\1/p' epipe_meta/capture.json)
    if [ -n "$said" ] && [ "$said" = "$kept" ]; then what="the sidecar holds the $kept pairs written"; else what="the sidecar holds $kept"; fi
    echo "rlg-sim exit $(cat epipe.rc): $what"
    ;;
  paper_threads)  # simulator | firmware through the block queue: the records of the one-thread run
    "$bin/rlg-paper" -d 70 --threads 1 --python '' -o paper_t1 > /dev/null 2>&1
    "$bin/rlg-paper" -d 70 --threads 2 --python '' -o paper_t2 > /dev/null 2>&1
    cmp paper_t1/records.csv paper_t2/records.csv
    echo "identical: $(grep -vc '^#' paper_t2/records.csv) lines"
    ;;
  *)
    echo "unknown case $case_name" >&2
    exit 2
    ;;
esac
