#!/usr/bin/env bash
# kill-trials.sh [N] [INTEGRATOR]: issue 27's campaign. N trials (default 100) of one render
# (the tiny pool, 32x32, 12 passes, INTEGRATOR pt|pm|sppm, default pm, a checkpoint after
# every pass); each trial kills it with SIGKILL at a random moment (0.05 to 1.05 s, about its length: kernel
# build, photon maps, passes, checkpoint writes and the final write all get hit), over and
# over, until a run gets through. After every kill it checks that the checkpoint, when there
# is one, reads back whole (waterlight render --resume refuses a corrupt one with exit 2),
# that the output, when there is one, is complete, and that once a checkpoint has existed,
# the checkpoint or the finished image still does. At the end of a trial the image must be
# the uninterrupted render's (waterlight compare: max_abs 0). Prints one line a trial and a
# summary; exit 1 if any trial failed. Run from the repository root after make.
set -u
N=${1:-100}
INTEG=${2:-pm}
BIN=${WL_BIN:-build/waterlight}
T=build/test-tmp/kill-trials
mkdir -p "$T"
export POCL_CACHE_DIR=${POCL_CACHE_DIR:-$PWD/build/pocl-cache}
ARGS=(render scenes/tiny_pool.json --set film.width=32 --set film.height=32 --set film.spp=12
      --set "integrator.type=\"$INTEG\"" --set integrator.global_photons=2000
      --set integrator.caustic_photons=5000 --set integrator.photons_per_pass=2000 --quiet)
"$BIN" "${ARGS[@]}" -o "$T/ref.exr" || { echo "reference render failed"; exit 1; }
fail=0 kills=0 bad_files=0
RANDOM=${SEED:-$$}
for ((t = 1; t <= N; ++t)); do
  rm -f "$T/k.exr" "$T/k.checkpoint.exr"
  k=0 seen=0 why=""
  for ((round = 0; round < 50; ++round)); do
    ms=$((50 + RANDOM % 1000))
    "$BIN" "${ARGS[@]}" --checkpoint 0 --resume -o "$T/k.exr" 2>"$T/err.txt" &
    pid=$!
    sleep "$(printf '%d.%03d' $((ms / 1000)) $((ms % 1000)))"
    kill -9 "$pid" 2>/dev/null
    wait "$pid"
    rc=$?
    if [ -e "$T/k.checkpoint.exr" ]; then
      seen=1
      # a checkpoint that does not read back makes --resume exit 2
      if ! "$BIN" compare "$T/k.checkpoint.exr" "$T/k.checkpoint.exr" >/dev/null 2>&1; then
        why="corrupt checkpoint after a kill at $ms ms"; bad_files=$((bad_files + 1)); break
      fi
    elif [ $seen = 1 ] && [ ! -e "$T/k.exr" ]; then
      why="checkpoint and image both missing after a kill at $ms ms"; bad_files=$((bad_files + 1)); break
    fi
    [ "$rc" -eq 0 ] && break
    if [ "$rc" -ne 137 ]; then why="exit $rc: $(tr '\n' ' ' < "$T/err.txt")"; break; fi
    k=$((k + 1))
  done
  kills=$((kills + k))
  if [ -z "$why" ] && [ ! -e "$T/k.exr" ]; then # every run killed (a loaded machine): finish it
    "$BIN" "${ARGS[@]}" --checkpoint 0 --resume -o "$T/k.exr" 2>"$T/err.txt" ||
      why="the last, unkilled run failed: $(tr '\n' ' ' < "$T/err.txt")"
  fi
  if [ -z "$why" ]; then
    m=$("$BIN" compare "$T/k.exr" "$T/ref.exr" --json 2>&1 | sed -n 's/.*"max_abs":\([^,]*\),.*/\1/p')
    [ "$m" = "0" ] || why="max_abs ${m:-?} against the uninterrupted render"
  fi
  if [ -n "$why" ]; then fail=$((fail + 1)); echo "trial $t: FAIL after $k kills: $why"
  else echo "trial $t: $k kills, then done: max_abs 0"; fi
done
echo "$INTEG: $N trials, $kills kills, $fail failed ($bad_files with a corrupt or missing file)"
[ "$fail" -eq 0 ]
