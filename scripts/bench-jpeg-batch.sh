#!/usr/bin/env bash
# A batch of stills against libjpeg-turbo (docs/performance.md, "A batch of stills"): the
# whole `elum analyze` process on 12 1920x1080 and 4 3840x2160 JPEGs against djpeg decoding
# the same files at full size and at 1/2 (`-scale 1/2`), at most two djpeg processes at a
# time (one file each: the machine's two cores). The commands take turns, ROUNDS times;
# every run's wall time is printed, then each command's median, min and max, and the ratios
# of the medians.
#
#   scripts/bench-jpeg-batch.sh [ELUM ...]        (default: target/release/elum)
#
# Several ELUM binaries (a before and an after) take turns in the same rounds. The batch is
# written to target/analysis-bench/batch/ by `cargo run --release --example jpeg_batch`
# (run here when the directory has no JPEG; BATCH=DIR to use others); djpeg is Debian's
# libjpeg-turbo-progs (scripts/setup.sh).
set -euo pipefail
cd "$(dirname "$0")/.."
ROUNDS=${ROUNDS:-5}
BATCH=${BATCH:-target/analysis-bench/batch}
ELUMS=("$@")
[ ${#ELUMS[@]} -gt 0 ] || ELUMS=(target/release/elum)
command -v djpeg >/dev/null || { echo "djpeg missing: apt-get install libjpeg-turbo-progs" >&2; exit 1; }
for e in "${ELUMS[@]}"; do [ -x "$e" ] || { echo "no elum binary at $e" >&2; exit 1; }; done
shopt -s nullglob
files=("$BATCH"/*.jpg)
if [ ${#files[@]} -eq 0 ]; then
  cargo run --release --example jpeg_batch -- "$BATCH" >&2
  files=("$BATCH"/*.jpg)
fi

djpeg_full() { printf '%s\n' "${files[@]}" | xargs -P 2 -n 1 djpeg -outfile /dev/null; }
djpeg_half() { printf '%s\n' "${files[@]}" | xargs -P 2 -n 1 djpeg -scale 1/2 -outfile /dev/null; }
elum_batch() { "$1" analyze "${files[@]}" --no-progress -q -o /dev/null; }

names=("djpeg full" "djpeg 1/2")
for e in "${ELUMS[@]}"; do names+=("elum $e"); done
declare -A times
now() { date +%s.%N; }
run() { # name, command...
  local name=$1 t0 t1
  shift
  t0=$(now)
  "$@"
  t1=$(now)
  local t
  t=$(echo "$t1 - $t0" | bc -l)
  times[$name]+="$t "
  printf '  %-40s %.3f s\n' "$name" "$t"
}

echo "${#files[@]} JPEGs in $BATCH; load $(cut -d' ' -f1-3 /proc/loadavg)"
# One untimed pass of each, so every file is in the page cache.
djpeg_full
for e in "${ELUMS[@]}"; do elum_batch "$e"; done
for r in $(seq 1 "$ROUNDS"); do
  echo "round $r (load $(cut -d' ' -f1 /proc/loadavg))"
  run "djpeg full" djpeg_full
  for e in "${ELUMS[@]}"; do run "elum $e" elum_batch "$e"; done
  run "djpeg 1/2" djpeg_half
done

median() { tr ' ' '\n' | grep . | sort -g | awk '{a[NR]=$1} END {print (NR%2 ? a[(NR+1)/2] : (a[NR/2]+a[NR/2+1])/2), a[1], a[NR]}'; }
echo
declare -A med
for n in "${names[@]}"; do
  read -r m lo hi < <(echo "${times[$n]}" | median)
  med[$n]=$m
  printf '%-42s median %.3f s (%.3f-%.3f)\n' "$n" "$m" "$lo" "$hi"
done
for e in "${ELUMS[@]}"; do
  n="elum $e"
  printf '%-42s %.2fx djpeg full, %.2fx djpeg 1/2\n' "$n" \
    "$(echo "${med[$n]} / ${med["djpeg full"]}" | bc -l)" \
    "$(echo "${med[$n]} / ${med["djpeg 1/2"]}" | bc -l)"
done
