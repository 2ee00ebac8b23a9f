#!/usr/bin/env bash
# Real references for the closed-loop bench (examples/closed_loop.rs, docs/placement.md,
# "The fit"): every photograph among OpenCV's sample images and evenly spaced frames of its
# three real clips (Megamind.avi, a film trailer; vtest.avi, a street; tree.avi), from
# Debian's `opencv-doc` package. Nothing is committed: they land in target/references/.
#
# The photographs are all of examples/data's photos, not a choice of them: the calibration
# boards (left*/right*), charts, logos, text, drawings and synthetic pictures are left out
# by name below, every other photo is kept.
set -euo pipefail
cd "$(dirname "$0")/.."
out=target/references
mkdir -p "$out/photos" "$out/frames" "$out/clips"
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
( cd "$work" && apt-get download opencv-doc >/dev/null )
dpkg-deb -x "$work"/opencv-doc_*.deb "$work/x"
data="$work/x/usr/share/doc/opencv-doc/examples/data"
for f in messi5.jpg baboon.jpg fruits.jpg building.jpg home.jpg orange.jpg apple.jpg \
         squirrel_cls.jpg butterfly.jpg aero1.jpg aero3.jpg board.jpg chicky_512.png \
         ela_original.jpg basketball1.png leuvenA.jpg stuff.jpg; do
  cp "$data/$f" "$out/photos/"
done
for clip in Megamind.avi vtest.avi tree.avi; do
  cp "$data/$clip" "$out/clips/"
done
# Frames: Megamind at 1, 3, 5, 7, 9 and 11 s; vtest at 10, 30, 50 and 70 s; tree at 10 s.
frame() { ffmpeg -v error -y -ss "$2" -i "$out/clips/$1" -frames:v 1 "$out/frames/${1%.avi}_$2s.png"; }
for t in 1 3 5 7 9 11; do frame Megamind.avi "$t"; done
for t in 10 30 50 70; do frame vtest.avi "$t"; done
frame tree.avi 10
echo "references: $(find "$out/photos" "$out/frames" -type f | wc -l) in $out"
