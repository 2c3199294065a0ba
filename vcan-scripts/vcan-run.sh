#!/usr/bin/env bash
# Runs CMD with vcan0 and vcan1 available: natively when this kernel has vcan and we may create
# interfaces, otherwise inside User-Mode Linux (uml-run.sh). Exits with CMD's exit code.
# ANGLEGW_VCAN=uml or ANGLEGW_VCAN=native forces one way.
set -euo pipefail
[ $# -ge 1 ] || { echo "usage: vcan-run.sh CMD [ARGS...]" >&2; exit 2; }
here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)

native_vcan_available() {
  [ "$(id -u)" -eq 0 ] || return 1
  modprobe vcan 2>/dev/null || true
  if ip link show vcan0 >/dev/null 2>&1; then return 0; fi
  ip link add dev vcan0 type vcan 2>/dev/null || return 1
}

mode=${ANGLEGW_VCAN:-auto}
if [ "$mode" = native ] || { [ "$mode" = auto ] && native_vcan_available; }; then
  "$here/setup-vcan.sh" >/dev/null
  exec "$@"
fi
echo "vcan-run: this kernel has no vcan; running inside User-Mode Linux" >&2
export ANGLEGW_IN_UML=1  # lets scripts inside pick rates one slow UML CPU sustains
exec "$here/uml-run.sh" "$@"
