#!/bin/bash
# replay.sh HARNESS BIN LOG FILE...: runs every FILE once through BIN (a full ASan+UBSan build of
# fuzz_HARNESS), 100 files a process with libFuzzer's (wall-clock) -timeout=60. A process that
# fails is run again one file a process, with no wall-clock timeout but at most 60 s of CPU time
# (ulimit -t): at idle priority on a loaded machine a file can wait longer than 60 s for its
# CPU, so only the CPU limit tells a hang. Every input that fails alone is listed in LOG.fail;
# the output goes to LOG. Exits non-zero if any input failed. (docs/fuzzing.md, "Builds")
set -u
h=$1 bin=$2 log=$3; shift 3
: > "$log"; : > "$log.fail"
export TMPDIR=$(mktemp -d)
files=("$@"); n=${#files[@]}
for ((i = 0; i < n; i += 100)); do
  batch=("${files[@]:i:100}")
  "$bin" -timeout=60 -rss_limit_mb=4096 "${batch[@]}" >> "$log" 2>&1 && continue
  for f in "${batch[@]}"; do
    (ulimit -t 60; exec "$bin" -timeout=0 -rss_limit_mb=4096 "$f") >> "$log" 2>&1 && continue
    echo "$f (status $?; 137: killed at the 60 s CPU limit)" >> "$log.fail"
  done
done
rm -rf "$TMPDIR"
echo "$h: $n inputs through $bin, $(wc -l < "$log.fail") failed"
test ! -s "$log.fail"
