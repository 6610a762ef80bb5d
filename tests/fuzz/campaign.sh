#!/bin/sh
# campaign.sh HARNESS SECONDS: libFuzzer runs of build/fuzz/nosan/fuzz_HARNESS (UBSan, no ASan;
# docs/fuzzing.md, "Builds") at the lowest CPU priority (idle.sh) on the corpus
# build/fuzz/campaign/corpus_HARNESS (make fuzz-campaign seeds it) for SECONDS in all. A run that
# stops on a finding (saved to build/fuzz/campaign/artifacts/HARNESS-*) is followed by another on
# the same corpus until the time is spent: a starved input's wall-clock timeout must not end the
# campaign. Logs: build/fuzz/campaign/HARNESS.N.log; every 300 s the last status line of the
# current log goes with a UTC time stamp to build/fuzz/campaign/HARNESS.cov (coverage over time).
# The mesh harness runs with glibc's malloc tuned so that Assimp's 16 MiB OBJ stream buffer is
# taken from the heap and reused from the first input on.
set -u
h=$1 secs=$2
dir=build/fuzz/campaign
mkdir -p "$dir/artifacts" "$dir/tmp_$h"
if [ "$h" = mesh ]; then
  export MALLOC_MMAP_THRESHOLD_=67108864 MALLOC_TRIM_THRESHOLD_=1073741824 MALLOC_TOP_PAD_=67108864
fi
export TMPDIR="$PWD/$dir/tmp_$h"
end=$(($(date +%s) + secs))
n=$(ls "$dir" | grep -c "^$h\.[0-9]*\.log$")
while [ $(($(date +%s) + 30)) -lt $end ]; do
  n=$((n + 1)); log="$dir/$h.$n.log"
  tests/fuzz/idle.sh build/fuzz/nosan/fuzz_"$h" -max_total_time=$((end - $(date +%s))) \
    -timeout=60 -rss_limit_mb=4096 -print_final_stats=1 -artifact_prefix="$dir/artifacts/$h-" \
    "$dir/corpus_$h" > "$log" 2>&1 &
  pid=$!
  while kill -0 "$pid" 2>/dev/null; do
    printf '%s %s %s\n' "$(date -u +%H:%M:%S)" "$n" "$(grep -a '^#' "$log" | tail -n 1)" >> "$dir/$h.cov"
    i=0; while [ $i -lt 60 ] && kill -0 "$pid" 2>/dev/null; do sleep 5; i=$((i + 1)); done
  done
  wait "$pid"; rc=$?
  printf '%s %s %s (end, rc %s)\n' "$(date -u +%H:%M:%S)" "$n" \
    "$(grep -a '^#' "$log" | tail -n 1)" "$rc" >> "$dir/$h.cov"
done
