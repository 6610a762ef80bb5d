#!/bin/bash
# render-frames.sbatch: an animation as a Slurm job array, one frame range per array task.
#
#   FIRST=0 LAST=239 PER_TASK=10 SCENE=scenes/ocean.json OUT=out/frames \
#   TIME_FIELD='shapes[sea].time' FPS=24 \
#     sbatch --array=0-23 tools/render-frames.sbatch
#
# Task i renders frames FIRST + i*PER_TASK .. min(FIRST + (i+1)*PER_TASK - 1, LAST) through
# 'tools/sweep.py frames --serial' (Slurm is the scheduler here; no Dask inside a task), so a
# frame is the same file whichever way it was rendered. Submit with --array=0-N where
# N = ceil((LAST - FIRST + 1) / PER_TASK) - 1; tasks past LAST exit 0 doing nothing.
# Run from the repository root on a shared file system, with build/waterlight built there.
# Without TIME_FIELD every frame is the same picture (the renderer has no --frames yet).
#SBATCH --job-name=waterlight-frames
#SBATCH --cpus-per-task=2
#SBATCH --time=02:00:00
#SBATCH --output=out/slurm-%A_%a.log
set -euo pipefail
cd "${SLURM_SUBMIT_DIR:-.}"
: "${SCENE:?set SCENE=scene.json}" "${FIRST:=0}" "${LAST:?set LAST=last frame}"
: "${PER_TASK:=1}" "${OUT:=out/frames}" "${FPS:=24}" "${TIME_FIELD:=}"
task=${SLURM_ARRAY_TASK_ID:?run as a job array: sbatch --array=0-N}
a=$((FIRST + task * PER_TASK))
b=$((a + PER_TASK - 1))
[ "$b" -gt "$LAST" ] && b=$LAST
if [ "$a" -gt "$LAST" ]; then
  echo "render-frames: task $task starts past LAST=$LAST: nothing to do"
  exit 0
fi
args=(frames "$SCENE" "$a:$b" --serial --out "$OUT" --fps "$FPS")
[ -n "$TIME_FIELD" ] && args+=(--time-field "$TIME_FIELD")
echo "render-frames: task $task: frames $a..$b of $SCENE -> $OUT"
exec /usr/bin/python3 tools/sweep.py "${args[@]}"
