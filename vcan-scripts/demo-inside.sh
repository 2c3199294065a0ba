#!/usr/bin/env bash
# The demo proper, run where vcan0 exists (demo.sh arranges that): cangen sends random frames into
# vcan0 and anglegw's transport prints what it receives.
set -euo pipefail
anglegw=$1
"$anglegw" monitor --iface vcan0 --count 20 &
monitor=$!
sleep 0.5
cangen vcan0 -g 50 -n 20 -L 8
wait "$monitor"
