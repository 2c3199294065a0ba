#!/usr/bin/env bash
# Loads vcan and creates vcan0 and vcan1, up. Idempotent; needs root (uses sudo otherwise).
set -euo pipefail
sudo_cmd=()
[ "$(id -u)" -ne 0 ] && sudo_cmd=(sudo)
for module in can can-raw vcan; do "${sudo_cmd[@]}" modprobe "$module" 2>/dev/null || true; done
for interface in "${@:-vcan0 vcan1}"; do
  for name in $interface; do
    ip link show "$name" >/dev/null 2>&1 || "${sudo_cmd[@]}" ip link add dev "$name" type vcan
    "${sudo_cmd[@]}" ip link set "$name" up
  done
done
