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
#   SUBJECTS=commands bench/live_bench.sh                   # CALIB_CMD -> CALIB_ACK latency only
#
# The "commands" subject (last, not rate-stepped): `anglegw command` against a keyed gateway with a
# store; NOP answers (the frame path) and SAVE answers (after the writer thread wrote the freshness
# file and the store, fsync'd: the ACK waits for the disk, the frame path does not).
set -uo pipefail
here=$(cd "$(dirname "$0")/.." && pwd)
build=${1:-$here/build/h-bench}
if ! ip link show vcan1 >/dev/null 2>&1; then
  exec "$here/vcan-scripts/uml-run.sh" env STEP_S="${STEP_S:-10}" RATES="${RATES:-}" SUBJECTS="${SUBJECTS:-}" \
    bash "$here/bench/live_bench.sh" "$build"
fi
step_s=${STEP_S:-10}
rates=${RATES:-"250 500 750 1000 1250 1500 1750 2000 2500 3000 4000"}
subjects=${SUBJECTS:-"forwarder gateway cangw commands"}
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
# CALIB_CMD (0x6C0 on vcan0) -> CALIB_ACK (0x6C8 on vcan1), one ack per command frame, in order.
command_latency() {
  umask 077; openssl rand -hex 16 > "$tmp/command.key"; umask 022
  "$anglegw" run --iface-in vcan0 --iface-out vcan1 --calib "$tmp/commands.json" --command-key "$tmp/command.key" \
    --log-level warn > "$tmp/subject.out" 2>&1 &
  local gateway=$!
  sleep 1
  for what in nop save; do
    local count=20; [ $what = save ] && count=8
    "$build/bench/latency_probe" --in vcan0 --out vcan1 --in-id 0x6C0 --out-id 0x6C8 \
      --duration $(( count * 2 + 3 )) > "$tmp/probe.out" &
    local probe=$!
    sleep 0.5
    for _ in $(seq 1 $count); do
      "$anglegw" command --iface-out vcan0 --iface-in vcan1 --key "$tmp/command.key" --timeout 2 $what > /dev/null
      sleep 1.1  # accepted commands: at most one a second
    done
    wait $probe
    # A SAVE run pairs each command's NOP and its SAVE: max is the SAVE's (the write), p50 the NOP's.
    echo "RESULT commands $what x$count: $(cat "$tmp/probe.out")"
  done
  kill -TERM $gateway; wait $gateway 2>/dev/null
}

declare -A best best_line done_with
for rate in $rates; do
  for subject in $subjects; do
    [ "$subject" = commands ] && continue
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
  [ "$subject" = commands ] && { command_latency; continue; }
  echo "RESULT $subject lossless_rate=${best[$subject]:-0} ${best_line[$subject]:-}"
done
