#!/usr/bin/env bash
# Offline replay end to end vs can-utils' log2asc on the same 100,000-frame log, timed in the
# same run, alternating, N rounds each (user+sys CPU time and wall time per run, the median and
# minimum reported). Figures, not assertions.
#
#   bench/replay_vs_log2asc.sh [BUILD_DIR (build/h-bench)] [ROUNDS (7)]
set -euo pipefail
here=$(cd "$(dirname "$0")/.." && pwd)
build=${1:-$here/build/h-bench}
rounds=${2:-7}
anglegw=$build/bin/anglegw
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
"$anglegw" simulate --duration 100 --output "$tmp/in.log" > /dev/null
echo "input: $(wc -l < "$tmp/in.log") lines, $(stat -c %s "$tmp/in.log") bytes; load: $(cut -d' ' -f1-3 /proc/loadavg)"
# One warm-up of each (page cache), then alternate.
"$anglegw" run --replay "$tmp/in.log" --output "$tmp/out.log" --calib "$tmp/none.json" --no-persist > /dev/null
log2asc -I "$tmp/in.log" -O "$tmp/out.asc" vcan0
echo "output: $(wc -l < "$tmp/out.log") frames (replay), $(wc -l < "$tmp/out.asc") lines (log2asc)"
measure() { python3 "$here/bench/measure.py" "$@" | cut -d" " -f1-2; }  # "cpu_s wall_s" of one run
: > "$tmp/replay"; : > "$tmp/log2asc"
for _ in $(seq "$rounds"); do
  measure "$anglegw" run --replay "$tmp/in.log" --output "$tmp/out.log" --calib "$tmp/none.json" --no-persist >> "$tmp/replay"
  measure log2asc -I "$tmp/in.log" -O "$tmp/out.asc" vcan0 >> "$tmp/log2asc"
done
stats() {  # column -> "median min"
  sort -g -k"$2" "$1" | awk -v c="$2" '{v[NR]=$c} END {printf "%.3f %.3f", v[int((NR+1)/2)], v[1]}'
}
read -r rc_med rc_min <<<"$(stats "$tmp/replay" 1)"; read -r rw_med rw_min <<<"$(stats "$tmp/replay" 2)"
read -r lc_med lc_min <<<"$(stats "$tmp/log2asc" 1)"; read -r lw_med lw_min <<<"$(stats "$tmp/log2asc" 2)"
printf "%-34s %10s %10s %10s %10s\n" "" "CPU med s" "CPU min s" "wall med" "wall min"
printf "%-34s %10s %10s %10s %10s\n" "anglegw run --replay (100k frames)" "$rc_med" "$rc_min" "$rw_med" "$rw_min"
printf "%-34s %10s %10s %10s %10s\n" "log2asc (same log)" "$lc_med" "$lc_min" "$lw_med" "$lw_min"
awk -v a="$rc_med" -v b="$lc_med" -v c="$rc_min" -v d="$lc_min" -v e="$rw_med" -v f="$lw_med" \
  'BEGIN {printf "ratio replay/log2asc: CPU median %.2fx, CPU min %.2fx, wall median %.2fx (target <= 1.5x)\n", a/b, c/d, e/f}'
echo "load after: $(cut -d' ' -f1-3 /proc/loadavg)"
