#!/usr/bin/env bash
# anim_measure.sh: the "Animation" figures of docs/performance.md (issue 25) for
# scenes/pool-sun.json at SIZE x SIZE, frames FRAMES, --quality preview:
#   A  the baseline build OLD (one renderer a frame, pm's caustic map),
#   B0 the build NEW with the same options (one kept renderer, BVH refit),
#   B  NEW with integrator.caustics "light_mesh" and CAUSTIC (200000) caustic photons left
#      for what the light mesh does not cover,
# in ROUNDS alternating rounds (seconds a frame: the stats' "seconds"); the first round's
# frames against a reference sequence R (NEW, pm, 10x the photons, REF_SPP spp): per-frame
# relMSE and the flicker figure (build/anim_metrics); and frozen-sea frames (--fps 1e6).
# Usage: OLD=bin OLD_KERNELS=dir NEW=bin NEW_KERNELS=dir METRICS=bin tools/anim_measure.sh OUTDIR
set -euo pipefail
out=${1:?usage: anim_measure.sh OUTDIR}
SIZE=${SIZE:-96}; FRAMES=${FRAMES:-0:4}; ROUNDS=${ROUNDS:-5}; REF_SPP=${REF_SPP:-512}
CAUSTIC=${CAUSTIC:-200000}; EQ_SPP=${EQ_SPP:-192}
mkdir -p "$out"
scene=scenes/pool-sun.json
common=(--quality preview --set film.width=$SIZE --set film.height=$SIZE --quiet)
lm=(--set integrator.caustics=light_mesh --set integrator.caustic_photons=$CAUSTIC)
run() { # tag binary kernels round [options]
  local tag=$1 bin=$2 kd=$3 k=$4; shift 4
  WL_KERNEL_DIR=$kd nice -n 19 "$bin" render $scene "${common[@]}" --frames $FRAMES "$@" \
    -o "$out/${tag}_r$k.exr" --stats-json "$out/${tag}_r$k.json"
}
for ((k = 0; k < ROUNDS; ++k)); do
  order=(A B0 B); ((k % 2)) && order=(B B0 A)
  for v in "${order[@]}"; do
    case $v in
      A) run A "$OLD" "$OLD_KERNELS" $k ;;
      B0) run B0 "$NEW" "$NEW_KERNELS" $k ;;
      B) run B "$NEW" "$NEW_KERNELS" $k "${lm[@]}" ;;
    esac
    echo "round $k $v done $(date +%T)"
  done
done
WL_KERNEL_DIR=$NEW_KERNELS nice -n 19 "$NEW" render $scene "${common[@]}" --frames $FRAMES \
  --set film.spp=$REF_SPP --set integrator.global_photons=2000000 \
  --set integrator.caustic_photons=22000000 --set integrator.seed=9 -o "$out/R.exr" \
  --stats-json "$out/R.json"
echo "reference done $(date +%T)"
a=${FRAMES%%:*}; b=${FRAMES##*:}
run Beq "$NEW" "$NEW_KERNELS" 0 "${lm[@]}" --set film.spp=$EQ_SPP
for v in A B0 B Beq; do "$METRICS" "$out/${v}_r0_%04d.exr" "$out/R_%04d.exr" $a $b > "$out/$v.metrics.json"; done
for v in A B; do
  bin=$NEW; kd=$NEW_KERNELS; extra=("${lm[@]}")
  [ $v = A ] && bin=$OLD && kd=$OLD_KERNELS && extra=()
  WL_KERNEL_DIR=$kd nice -n 19 "$bin" render $scene "${common[@]}" --frames 0:2 --fps 1e6 \
    "${extra[@]}" -o "$out/${v}_frozen.exr"
  "$METRICS" "$out/${v}_frozen_%04d.exr" - 0 2 > "$out/$v.frozen.json"
done
echo "all done $(date +%T)"
