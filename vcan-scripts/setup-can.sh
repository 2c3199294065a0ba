#!/usr/bin/env bash
# Brings up a real CAN or CAN FD adapter: setup-can.sh IF BITRATE [DBITRATE]
# e.g. setup-can.sh can0 500000          (classic CAN, 500 kbit/s)
#      setup-can.sh can0 500000 2000000  (CAN FD, 2 Mbit/s data phase)
# restart-ms lets the controller recover from bus-off by itself after 100 ms.
set -euo pipefail
if [ $# -lt 2 ]; then echo "usage: setup-can.sh IF BITRATE [DBITRATE]" >&2; exit 2; fi
interface=$1 bitrate=$2 dbitrate=${3:-}
sudo_cmd=()
[ "$(id -u)" -ne 0 ] && sudo_cmd=(sudo)
"${sudo_cmd[@]}" ip link set "$interface" down
if [ -n "$dbitrate" ]; then
  "${sudo_cmd[@]}" ip link set "$interface" type can bitrate "$bitrate" dbitrate "$dbitrate" fd on restart-ms 100
else
  "${sudo_cmd[@]}" ip link set "$interface" type can bitrate "$bitrate" restart-ms 100
fi
"${sudo_cmd[@]}" ip link set "$interface" txqueuelen 1000
"${sudo_cmd[@]}" ip link set "$interface" up
ip -details link show "$interface"
