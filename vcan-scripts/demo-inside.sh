#!/usr/bin/env bash
# The demo proper, run where vcan0 exists (demo.sh arranges that):
#   1. EOL: a simulated stepping bench (36 positions) logged offline, calibrated with `anglegw calibrate`
#      into ./anglegw-calib.json, the gateway's default store;
#   2. live: `anglegw run` with embedded defaults (anglegw.dbc compiled in, vcan0 in and out, sensor 1),
#      the sensor simulator sending SENSOR_RAW on vcan0 in real time, candump recording the bus;
#   3. a few decoded ANGLE_OUT frames, then the angle error against the simulator's truth.
set -euo pipefail
anglegw=$1
here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
# tmpfs when there is one: inside User-Mode Linux the host filesystem is slow to write to.
work=$(mktemp -d "$( [ -d /dev/shm ] && [ -w /dev/shm ] && echo /dev/shm || echo /tmp)/anglegw-demo.XXXXXX")
trap 'kill $(jobs -p) 2>/dev/null || true; [ -z "${DEMO_KEEP:-}" ] || cp -r "$work"/. "$DEMO_KEEP"; rm -rf "$work"' EXIT
cd "$work"
# One slow CPU inside User-Mode Linux: 200 frames/s; natively the sensor's real 1 kHz.
rate=${DEMO_RATE:-$([ -n "${ANGLEGW_IN_UML:-}" ] && echo 200 || echo 1000)}
seconds=${DEMO_SECONDS:-6}
# The same sensor (offsets, amplitude mismatch, phase error, noise) on the bench and in the car.
sensor=(--offset-x 320 --offset-y -210 --amplitude-x 10400 --amplitude-y 9650 --phase-x 0.4 --phase-y 2.2 --noise 3 --seed 5)

echo "== 1. EOL calibration on a simulated stepping bench"
"$anglegw" simulate "${sensor[@]}" --bench stepping --positions 36 --duration 12 --output bench.log > /dev/null
"$anglegw" calibrate --method nllsq --log bench.log --calib anglegw-calib.json

echo
echo "== 2. gateway on vcan0 with embedded defaults; sensor simulator at ${rate} Hz for ${seconds} s"
"$anglegw" run --log-level warn --stats 1 > stats.jsonl &
gateway=$!
candump -r 4194304 -L vcan0,0A0:7FF,0B0:7FF > bus.log &
capture=$!
sleep 1
"$anglegw" simulate "${sensor[@]}" --iface vcan0 --rate "$rate" --duration "$seconds" \
  --motion sine --sweep-turns 1.5 --sweep-period 4 --truth truth.csv --json
sleep 0.5
kill -TERM "$gateway"; wait "$gateway" || true
kill -INT "$capture"; wait "$capture" 2>/dev/null || true

echo
echo "== 3. decoded ANGLE_OUT frames (every 500th)"
"$anglegw" dbc decode "$here/../dbc/anglegw.dbc" bus.log > decoded.jsonl
grep '"ANGLE_OUT"' decoded.jsonl | awk 'NR % 500 == 1' | head -n 12
echo
python3 "$here/angle_error.py" decoded.jsonl truth.csv
echo "gateway counters: $(tail -n 1 stats.jsonl)"
