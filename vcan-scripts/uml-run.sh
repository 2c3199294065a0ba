#!/usr/bin/env bash
# Runs CMD inside Debian's User-Mode Linux kernel with vcan0 and vcan1, for kernels without CAN.
# The host filesystem is the UML root (hostfs), so CMD sees this very working tree.
# Exits with CMD's exit code and passes its output through.
set -euo pipefail
[ $# -ge 1 ] || { echo "usage: uml-run.sh CMD [ARGS...]" >&2; exit 2; }

uml_kernel=${ANGLEGW_UML_KERNEL:-/usr/bin/linux.uml}
[ -x "$uml_kernel" ] || { echo "uml-run: $uml_kernel missing (apt-get install user-mode-linux)" >&2; exit 3; }
modules_dir=$(ls -d /usr/lib/uml/modules/* 2>/dev/null | head -n 1)
[ -n "$modules_dir" ] || { echo "uml-run: no UML modules folder under /usr/lib/uml/modules" >&2; exit 3; }

work=$(mktemp -d /tmp/anglegw-uml.XXXXXX)
trap 'rm -rf "$work"' EXIT

# The command, its folder and environment travel to the UML init as a script.
{
  echo "cd $(printf '%q' "$PWD")"
  while IFS= read -r -d '' entry; do
    name=${entry%%=*}
    case "$name" in ''|*[!A-Za-z0-9_]*|PWD|OLDPWD|SHLVL|_|TERM) continue ;; esac
    echo "export $name=$(printf '%q' "${entry#*=}")"
  done < /proc/self/environ
  printf '%q ' "$@"; echo
} > "$work/cmd.sh"

cat > "$work/init.sh" <<INIT
#!/bin/bash
# PID 1 inside UML: prepare the kernel, make vcan0/vcan1, run the command, power off.
export PATH=/usr/local/sbin:/usr/local/bin:/usr/sbin:/usr/bin:/sbin:/bin
mount -t proc proc /proc
mount -t sysfs sysfs /sys
mount -t tmpfs tmpfs /run
mount -t tmpfs tmpfs /dev/shm 2>/dev/null
mkdir -p /lib/modules/\$(uname -r) 2>/dev/null
mount --bind $modules_dir /lib/modules/\$(uname -r)
for module in can can-raw can-bcm can-gw vcan vxcan sch_tbf; do modprobe \$module || echo "uml-run: modprobe \$module failed"; done
ip link set lo up
# One slow CPU: let bursts queue instead of dropping them before any socket sees them.
sysctl -q -w net.core.netdev_max_backlog=10000 net.core.rmem_max=8388608 net.core.rmem_default=1048576 2>/dev/null
for interface in vcan0 vcan1; do ip link add dev \$interface type vcan && ip link set \$interface up; done
umount /lib/modules/\$(uname -r)
bash $work/cmd.sh < /dev/null > $work/out 2>&1 &
tail_wait=\$!
wait \$tail_wait
echo \$? > $work/rc
sync
poweroff -f
INIT
chmod +x "$work/init.sh"

# Stream CMD's output as it appears; the UML console itself is discarded.
: > "$work/out"
tail -n +1 -f "$work/out" --pid=$$ &
tail_pid=$!
"$uml_kernel" rootfstype=hostfs rootflags=/ rw mem=${ANGLEGW_UML_MEM:-1024M} \
  init="$work/init.sh" con=null con0=null,fd:2 quiet > /dev/null 2> "$work/console" < /dev/null || true
sleep 0.3
kill "$tail_pid" 2>/dev/null || true
wait "$tail_pid" 2>/dev/null || true
if [ ! -f "$work/rc" ]; then
  echo "uml-run: the command did not finish inside UML; kernel console:" >&2
  tail -n 30 "$work/console" >&2
  exit 3
fi
exit "$(cat "$work/rc")"
