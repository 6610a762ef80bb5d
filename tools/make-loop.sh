#!/usr/bin/env bash
# make-loop.sh: renders an animation's frames and assembles them into a looping GIF and MP4.
#
#   tools/make-loop.sh SCENE FIRST:LAST OUTDIR [waterlight render options...]
#   e.g. tools/make-loop.sh scenes/pool-sun.json 0:95 out/loop --quality preview
#
# Frames are rendered by one `waterlight render --frames A:B --fps 24 --resume` (the kernels are
# built once; a killed run restarted keeps its finished frames), as OUTDIR/frame_NNNN.png, then
# ffmpeg (Debian package `ffmpeg`) makes OUTDIR/loop.gif (palette per clip) and OUTDIR/loop.mp4.
# Every frame uses the scene's seed, so photon and camera sample streams repeat from frame to
# frame and only the waves change: no flicker beyond the motion of the caustics. For many
# frames on several machines use tools/sweep.py frames or tools/render-frames.sbatch first and
# this script only to assemble (it skips frames that exist).
set -euo pipefail
if [ $# -lt 3 ]; then
  sed -n '2,12p' "$0" | sed 's/^# \{0,1\}//'
  exit 2
fi
scene=$1 range=$2 out=$3
shift 3
bin=${WL_BIN:-build/waterlight}
fps=${FPS:-24}
command -v ffmpeg >/dev/null || { echo "make-loop.sh: ffmpeg not found (apt-get install ffmpeg)" >&2; exit 1; }
[ -x "$bin" ] || { echo "make-loop.sh: $bin not built (make all)" >&2; exit 1; }
mkdir -p "$out"
"$bin" render "$scene" --frames "$range" --fps "$fps" --resume -o "$out/frame.png" --quiet "$@"
first=${range%%:*}
ffmpeg -loglevel error -y -framerate "$fps" -start_number "$first" -i "$out/frame_%04d.png" \
  -vf "split[a][b];[a]palettegen=stats_mode=full[p];[b][p]paletteuse=dither=bayer" \
  -loop 0 "$out/loop.gif"
ffmpeg -loglevel error -y -framerate "$fps" -start_number "$first" -i "$out/frame_%04d.png" \
  -c:v libx264 -pix_fmt yuv420p -crf 20 "$out/loop.mp4"
echo "make-loop.sh: wrote $out/loop.gif and $out/loop.mp4"
