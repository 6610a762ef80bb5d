#!/usr/bin/env bash
# run-tests.sh BIN...: runs each cmocka test binary, keeps going after a failure, and prints
# one closing line "N passed, N failed" totalled over all binaries. Exit 1 if any failed.
set -u
pass=0; fail=0; bad=()
for t in "$@"; do
  echo "== $t"
  log=$(mktemp)
  t0=$(date +%s.%N)
  "$t" 2>&1 | tee "$log"
  rc=${PIPESTATUS[0]}
  awk -v t="$t" -v a="$t0" -v b="$(date +%s.%N)" 'BEGIN { printf "== %s: %.1f s\n", t, b - a }'
  p=$(awk '/^\[  PASSED  \] [0-9]+ test/ {s += $4} END {print s + 0}' "$log")
  f=$(awk '/^\[  FAILED  \] [0-9]+ test/ {s += $4} END {if (s) print s}' "$log")
  pass=$((pass + ${p:-0})); fail=$((fail + ${f:-0}))
  if [ "$rc" -ne 0 ]; then bad+=("$t"); [ -z "$f" ] && fail=$((fail + 1)); fi
  rm -f "$log"
done
echo
[ ${#bad[@]} -gt 0 ] && echo "failing binaries: ${bad[*]}"
echo "$pass passed, $fail failed"
[ ${#bad[@]} -eq 0 ]
