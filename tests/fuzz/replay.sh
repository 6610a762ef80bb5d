#!/bin/bash
# replay.sh HARNESS BIN LOG FILE...: runs every FILE once through BIN (a full ASan+UBSan build of
# fuzz_HARNESS), 100 files a process; a process that fails is run again one file a process, so
# that every failing input is named. Failing inputs are listed in LOG.fail; the output in LOG.
# Exits non-zero if any input failed. (docs/fuzzing.md, "Builds")
set -u
h=$1 bin=$2 log=$3; shift 3
: > "$log"; : > "$log.fail"
export TMPDIR=$(mktemp -d)
run() { "$bin" -timeout=60 -rss_limit_mb=4096 "$@" >> "$log" 2>&1; }
files=("$@"); n=${#files[@]}
for ((i = 0; i < n; i += 100)); do
  batch=("${files[@]:i:100}")
  run "${batch[@]}" && continue
  for f in "${batch[@]}"; do run "$f" || echo "$f" >> "$log.fail"; done
done
rm -rf "$TMPDIR"
echo "$h: $n inputs through $bin, $(wc -l < "$log.fail") failed"
test ! -s "$log.fail"
