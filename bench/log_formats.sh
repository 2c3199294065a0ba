#!/usr/bin/env bash
# Log formats on the same 1,000,000-frame log, timed in the same run against the tools CAN users
# already have, alternating, N rounds each (user+sys CPU time, wall time and peak RSS of each run;
# the median CPU time of the rounds reported, and the ratio of medians). Figures, not assertions.
#
#   reading ASC        anglegw convert in.asc out.log    vs  asc2log -I in.asc -O out.log
#   writing ASC        anglegw convert in.log out.asc    vs  log2asc -I in.log -O out.asc vcan0
#   reading BLF        anglegw dbc decode EMPTY.dbc in.blf   vs  python-can: for m in BLFReader(in.blf): pass
#                      (both read every record and do nothing with it)
#   writing BLF        anglegw convert in.log out.blf    vs  python-can: CanutilsLogReader -> BLFWriter
#                      (both read the same candump log and write it as BLF)
#   candump            reading: anglegw dbc decode EMPTY.dbc in.log; writing: simulate --output;
#                      end to end: run --replay; this build vs BASELINE (a build of today's main)
#   dbc decode         anglegw dbc decode (JSON lines)   vs  log2asc on the same log; vs BASELINE, and
#                      the JSON output compared byte for byte with BASELINE's
#
#   bench/log_formats.sh [BUILD_DIR (build/ci)] [BASELINE_BUILD_DIR (none)] [ROUNDS (5)] [FRAMES (1000000)]
set -euo pipefail
here=$(cd "$(dirname "$0")/.." && pwd)
build=${1:-$here/build/ci}
baseline=${2:-}
rounds=${3:-5}
frames=${4:-1000000}
anglegw=$build/bin/anglegw
python=/usr/bin/python3
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT

measure() { "$python" "$here/bench/measure.py" "$@"; }  # "cpu_s wall_s maxrss_kib" of one run
median() { sort -g -k"$2" "$1" | awk -v c="$2" '{v[NR]=$c} END {printf "%.3f", v[int((NR+1)/2)]}'; }
peak() { sort -g -k3 "$1" | tail -n 1 | awk '{printf "%.1f", $3 / 1024}'; }

cat > "$tmp/pycan.py" <<'EOF'
import sys, can
what, src = sys.argv[1:3]
if what == "read":
    for m in can.BLFReader(src):
        pass
else:
    reader, writer = can.CanutilsLogReader(src), can.BLFWriter(sys.argv[3])
    for m in reader:
        writer.on_message_received(m)
    writer.stop()
EOF
printf 'VERSION ""\n' > "$tmp/empty.dbc"  # no messages: decode reads every record and prints nothing

duration=$(( frames / 1000 ))
"$anglegw" simulate --duration "$duration" --output "$tmp/in.log" > /dev/null
"$anglegw" convert "$tmp/in.log" "$tmp/in.asc" > /dev/null
"$anglegw" convert "$tmp/in.log" "$tmp/in.blf" > /dev/null
echo "input: $(wc -l < "$tmp/in.log") frames; candump $(stat -c %s "$tmp/in.log") B, ASC $(stat -c %s "$tmp/in.asc") B, BLF $(stat -c %s "$tmp/in.blf") B"
echo "load: $(cut -d' ' -f1-3 /proc/loadavg); rounds: $rounds"

# name|command ...  pairs run alternately; each pair: subject and reference.
declare -a names commands
add() { names+=("$1"); commands+=("$2"); }
add asc_read_anglegw   "$anglegw convert $tmp/in.asc $tmp/o1.log"
add asc_read_asc2log   "asc2log -I $tmp/in.asc -O $tmp/o2.log"
add asc_write_anglegw  "$anglegw convert $tmp/in.log $tmp/o1.asc"
add asc_write_log2asc  "log2asc -I $tmp/in.log -O $tmp/o2.asc vcan0"
add blf_read_anglegw   "$anglegw dbc decode $tmp/empty.dbc $tmp/in.blf"
add blf_read_pythoncan "$python $tmp/pycan.py read $tmp/in.blf"
add blf_write_anglegw  "$anglegw convert $tmp/in.log $tmp/o3.blf"
add blf_write_pythoncan "$python $tmp/pycan.py write $tmp/in.log $tmp/o4.blf"
add decode_anglegw     "$anglegw dbc decode $here/dbc/anglegw.dbc $tmp/in.log"
add decode_log2asc     "log2asc -I $tmp/in.log -O $tmp/o5.asc vcan0"
add candump_convert    "$anglegw convert $tmp/in.log $tmp/o6.log"
add candump_read_new   "$anglegw dbc decode $tmp/empty.dbc $tmp/in.log"
add replay_new         "$anglegw run --replay $tmp/in.log --output $tmp/o7.log --calib $tmp/none.json --no-persist --log-level warn"
add simulate_new       "$anglegw simulate --duration $duration --output $tmp/o8.log"
if [ -n "$baseline" ]; then
  old=$baseline/bin/anglegw
  add replay_old       "$old run --replay $tmp/in.log --output $tmp/o9.log --calib $tmp/none.json --no-persist --log-level warn"
  add simulate_old     "$old simulate --duration $duration --output $tmp/o10.log"
  add decode_old       "$old dbc decode $here/dbc/anglegw.dbc $tmp/in.log"
  add candump_read_old "$old dbc decode $tmp/empty.dbc $tmp/in.log"
fi

for name in "${names[@]}"; do : > "$tmp/$name"; done
for round in $(seq "$rounds"); do
  for i in "${!names[@]}"; do
    # python-can takes minutes per round: three rounds of it are enough for a ratio of 50 or more.
    case "${names[$i]}" in *pythoncan) [ "$round" -gt 3 ] && continue ;; esac
    # shellcheck disable=SC2086
    measure ${commands[$i]} >> "$tmp/${names[$i]}"
  done
done

printf "\n%-22s %10s %10s %12s\n" "" "CPU med s" "wall med s" "peak RSS MiB"
for name in "${names[@]}"; do
  printf "%-22s %10s %10s %12s\n" "$name" "$(median "$tmp/$name" 1)" "$(median "$tmp/$name" 2)" "$(peak "$tmp/$name")"
done
ratio() { awk -v a="$(median "$tmp/$1" 1)" -v b="$(median "$tmp/$2" 1)" -v t="$3" 'BEGIN {printf "%-44s %6.2fx\n", t, a / b}'; }
echo
ratio asc_read_anglegw asc_read_asc2log "reading ASC, anglegw / asc2log:"
ratio asc_write_anglegw asc_write_log2asc "writing ASC, anglegw / log2asc:"
ratio blf_read_pythoncan blf_read_anglegw "reading BLF, python-can / anglegw (faster by):"
ratio blf_write_pythoncan blf_write_anglegw "writing BLF, python-can / anglegw (faster by):"
ratio decode_anglegw decode_log2asc "dbc decode / log2asc (goal <= 1.0x):"
if [ -n "$baseline" ]; then
  ratio candump_read_new candump_read_old "reading candump, this build / baseline:"
  ratio replay_new replay_old "run --replay, this build / baseline:"
  ratio simulate_new simulate_old "simulate --output, this build / baseline:"
  ratio decode_anglegw decode_old "dbc decode, this build / baseline:"
  "$anglegw" dbc decode "$here/dbc/anglegw.dbc" "$tmp/in.log" > "$tmp/new.jsonl"
  "$old" dbc decode "$here/dbc/anglegw.dbc" "$tmp/in.log" > "$tmp/old.jsonl"
  if cmp -s "$tmp/new.jsonl" "$tmp/old.jsonl"; then
    echo "dbc decode JSON lines: byte-identical to the baseline's ($(wc -l < "$tmp/new.jsonl") lines)"
  else
    echo "dbc decode JSON lines: DIFFER from the baseline's"; cmp "$tmp/new.jsonl" "$tmp/old.jsonl" || true
  fi
fi
# Every conversion read back: the same frames as the input.
"$anglegw" convert "$tmp/o1.asc" "$tmp/check.log" --channel-map 1=vcan0 > /dev/null
cmp -s <(sed 's/ R$//' "$tmp/check.log") "$tmp/in.log" && echo "ASC written and read back: identical to the input" || echo "ASC round trip: DIFFERS"
"$anglegw" convert "$tmp/o3.blf" "$tmp/check.log" --channel-map 1=vcan0 > /dev/null
cmp -s <(sed 's/ R$//' "$tmp/check.log") "$tmp/in.log" && echo "BLF written and read back: identical to the input" || echo "BLF round trip: DIFFERS"
echo "load after: $(cut -d' ' -f1-3 /proc/loadavg)"
