#!/usr/bin/env bash
# Live comparison on one vcan pair (input vcan0, output vcan1): the gateway (`anglegw run`), a plain
# read-then-write forwarder (bench/forwarder.cpp: the gateway's transport, no processing) and the
# kernel's can-gw (`cangw -A -s vcan0 -d vcan1 -e`). For each, the rate is stepped upward (sender:
# `anglegw simulate --iface vcan0 --rate R`) until a step loses frames, the subjects taking turns at
# each rate; the probe
# (bench/latency_probe.cpp) counts frames on both interfaces and measures per-frame latency from
# kernel receive timestamps (SO_TIMESTAMPNS) on vcan0 and vcan1; the subject's CPU time per step
# comes from /proc. Figures, not assertions.
#
#   bench/live_bench.sh [BUILD_DIR (build/h-bench)]        # re-executes itself inside UML when
#   STEP_S=10 RATES="250 500 ..." bench/live_bench.sh       # vcan0/vcan1 are missing
set -uo pipefail
here=$(cd "$(dirname "$0")/.." && pwd)
build=${1:-$here/build/h-bench}
if ! ip link show vcan1 >/dev/null 2>&1; then
  exec "$here/vcan-scripts/uml-run.sh" env STEP_S="${STEP_S:-10}" RATES="${RATES:-}" SUBJECTS="${SUBJECTS:-}" \
    bash "$here/bench/live_bench.sh" "$build"
fi
step_s=${STEP_S:-10}
rates=${RATES:-"250 500 750 1000 1250 1500 1750 2000 2500 3000 4000"}
subjects=${SUBJECTS:-"forwarder gateway cangw"}
anglegw=$build/bin/anglegw
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
echo "live_bench: kernel $(uname -r), $(nproc) CPU, step ${step_s} s, rates: $rates"

start_subject() {
  case $1 in
    forwarder) "$build/bench/forwarder" --in vcan0 --out vcan1 > "$tmp/subject.out" 2>&1 & subject_pid=$! ;;
    gateway) "$anglegw" run --iface-in vcan0 --iface-out vcan1 --no-persist --calib "$tmp/none.json" \
               --log-level warn > "$tmp/subject.out" 2>&1 & subject_pid=$! ;;
    cangw) cangw -A -s vcan0 -d vcan1 -e; subject_pid="" ;;
  esac
  sleep 1
}
stop_subject() {
  if [ -n "$subject_pid" ]; then kill -TERM "$subject_pid" 2>/dev/null; wait "$subject_pid" 2>/dev/null; fi
  [ "$1" = cangw ] && cangw -F
}
field() { sed -n "s/.*\"$1\":\([-0-9.]*\).*/\1/p" <<<"$2"; }

# CPU seconds (user + system) the subject process has used so far; "-" for the in-kernel can-gw.
cpu_seconds() {
  [ -n "$subject_pid" ] && [ -r "/proc/$subject_pid/stat" ] || { echo "-"; return; }
  awk -v hz="$(getconf CLK_TCK)" '{ sub(/^.*\) /, ""); printf "%.2f", ($12 + $13) / hz }' "/proc/$subject_pid/stat"
}

# Rates outer, subjects inner: the subjects take turns at each rate, so a slow phase of the host
# (UML shares it) falls on all of them alike. A subject leaves at its first lossy step.
declare -A best best_line done_with
for rate in $rates; do
  for subject in $subjects; do
    [ -n "${done_with[$subject]:-}" ] && continue
    out_id=0xA0; [ "$subject" = gateway ] && out_id=0xB0
    start_subject "$subject"
    "$build/bench/latency_probe" --in vcan0 --out vcan1 --in-id 0xA0 --out-id $out_id \
      --duration $((step_s + 3)) > "$tmp/probe.out" &
    probe=$!
    sleep 0.5
    "$anglegw" simulate --iface vcan0 --rate "$rate" --duration "$step_s" --motion constant > /dev/null 2> "$tmp/sim.err"
    wait $probe
    cpu=$(cpu_seconds)
    stop_subject "$subject"
    line=$(cat "$tmp/probe.out")
    in=$(field in "$line"); lost=$(field lost "$line")
    expected=$(( rate * step_s ))
    echo "  $subject rate $rate/s: $line (expected in: $expected; subject CPU ${cpu} s)"
    if [ "${lost:-1}" != 0 ] || [ "${in:-0}" -lt $(( expected * 99 / 100 )) ]; then
      [ "${in:-0}" -lt $(( expected * 99 / 100 )) ] && echo "    (sender or probe fell short of the rate)"
      done_with[$subject]=1
      continue
    fi
    best[$subject]=$rate; best_line[$subject]=$line
  done
done
for subject in $subjects; do
  echo "RESULT $subject lossless_rate=${best[$subject]:-0} ${best_line[$subject]:-}"
done
