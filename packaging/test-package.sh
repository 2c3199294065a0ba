#!/usr/bin/env bash
# test-package.sh BUILD_DIR: builds the Debian package from BUILD_DIR (cpack, no new build), checks
# its metadata and contents, runs lintian, installs it with dpkg, uses the installed gateway from a
# folder outside the source tree, verifies the systemd unit, and purges it again.
# Needs root (dpkg -i); prints one line per check and exits non-zero on the first failure.
set -euo pipefail
build=$(cd "$1" && pwd)
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
work=$(mktemp -d /tmp/anglegw-package.XXXXXX)
sudo_cmd=()
[ "$(id -u)" -eq 0 ] || sudo_cmd=(sudo)
installed_by_us=0
cleanup() {
  if [ "$installed_by_us" = 1 ]; then "${sudo_cmd[@]}" dpkg --purge anglegw >/dev/null 2>&1 || true; fi
  rm -rf "$work"
}
trap cleanup EXIT
fail() { echo "FAIL: $*" >&2; exit 1; }
ok() { echo "ok: $*"; }

if dpkg-query -W -f='${Status}' anglegw 2>/dev/null | grep -q "install ok installed"; then
  fail "an anglegw package is already installed on this machine: dpkg --purge anglegw first"
fi

# 1. The package, from the existing build.
cpack --config "$build/CPackConfig.cmake" -B "$work/out" > "$work/cpack.log" 2>&1 || { cat "$work/cpack.log"; fail "cpack"; }
version=$(sed -n 's/^project(anglegw VERSION \([0-9.]*\).*/\1/p' "$root/CMakeLists.txt")
arch=$(dpkg --print-architecture)
deb="$work/out/anglegw_${version}_${arch}.deb"
[ -f "$deb" ] || { ls "$work/out"; fail "expected $deb (CPACK_DEBIAN_FILE_NAME=DEB-DEFAULT)"; }
ok "built $(basename "$deb") ($(stat -c %s "$deb") bytes)"

# 2. Metadata.
info=$(dpkg-deb --info "$deb")
for field in "Package: anglegw" "Version: $version" "Architecture: $arch" "Section: misc"; do
  grep -q "^ $field$" <<<"$info" || fail "control lacks '$field'"
done
depends=$(sed -n 's/^ Depends: //p' <<<"$info")
for dependency in libc6 libstdc++6 libsystemd0 adduser; do
  grep -q "$dependency" <<<"$depends" || fail "Depends lacks $dependency (dpkg-shlibdeps): $depends"
done
description=$(sed -n '/^ Description:/,$p' <<<"$info" | tail -n +2)
[ "$(wc -l <<<"$description")" -ge 3 ] || fail "empty extended description"
conffiles=$(dpkg-deb --ctrl-tarfile "$deb" | tar -xO ./conffiles)
[ "$conffiles" = "/etc/anglegw/gateway.toml" ] || fail "conffiles: '$conffiles'"
ok "control: Depends: $depends"

# 3. Contents.
contents=$(dpkg-deb --contents "$deb" | awk '{print $NF}' | sed 's#^\./#/#')
expect() { grep -qx "$1" <<<"$contents" || fail "package lacks $1"; }
expect /usr/bin/anglegw
expect /etc/anglegw/gateway.toml
expect /lib/systemd/system/anglegw.service
expect "/lib/systemd/system/anglegw-can@.service"
expect "/lib/systemd/system/anglegw-vcan@.service"
expect /usr/lib/sysusers.d/anglegw.conf
expect /usr/share/anglegw/dbc/anglegw.dbc
expect /usr/share/anglegw/dbc/opendbc/vw_mqb.dbc
expect /usr/share/anglegw/dbc/opendbc/LICENSE
expect /usr/share/anglegw/configs/roles-vw-lwi01.toml
expect /usr/share/anglegw/configs/gateway.toml
expect /usr/share/doc/anglegw/copyright
expect /usr/share/doc/anglegw/changelog.gz
expect /usr/share/doc/anglegw/README.md
expect /usr/share/man/man1/anglegw.1.gz
expect /usr/lib/python3/dist-packages/anglegw/__init__.py
expect /usr/lib/python3/dist-packages/anglegw/batch.py
grep -q "^/usr/lib/python3/dist-packages/anglegw/_core\.cpython-.*\.so$" <<<"$contents" || fail "package lacks the Python extension"
dpkg-deb --field "$deb" Depends | grep -q "python3-numpy" || fail "Depends lacks python3-numpy: $(dpkg-deb --field "$deb" Depends)"
for command in $("$build/bin/anglegw" --help | sed -n '/^Subcommands:/,/^$/p' | sed -n 's/^  \([a-z][a-z-]*\)  .*/\1/p'); do
  expect "/usr/share/man/man1/anglegw-$command.1.gz"
done
if grep -q "$root" < <(dpkg-deb --fsys-tarfile "$deb" | tar -xO ./usr/bin/anglegw | strings); then
  fail "/usr/bin/anglegw refers to the source tree $root"
fi
dpkg-deb --fsys-tarfile "$deb" | tar -xO ./usr/bin/anglegw > "$work/anglegw.bin"
file "$work/anglegw.bin" | grep -q "stripped" && ! file "$work/anglegw.bin" | grep -q "not stripped" || fail "unstripped binary"
ok "contents: $(wc -l <<<"$contents") entries, binary stripped, no source path"

# 4. lintian: no errors (warnings are listed).
lintian --fail-on error --tag-display-limit 0 "$deb" > "$work/lintian.log" 2>&1 || { cat "$work/lintian.log"; fail "lintian errors"; }
ok "lintian: no errors, $(grep -c '^W:' "$work/lintian.log" || true) warnings"
sed 's/^/  /' "$work/lintian.log"

# 5. Install, use from outside the tree, verify the unit.
"${sudo_cmd[@]}" dpkg -i "$deb" > "$work/dpkg.log" 2>&1 || { cat "$work/dpkg.log"; fail "dpkg -i"; }
installed_by_us=1
[ "$(command -v anglegw)" = /usr/bin/anglegw ] || fail "anglegw on PATH is $(command -v anglegw)"
/usr/bin/anglegw --version | grep -qx "anglegw $version" || fail "anglegw --version: $(/usr/bin/anglegw --version)"
getent passwd anglegw > /dev/null || fail "no system user anglegw"
ok "installed: $(/usr/bin/anglegw --version), user $(getent passwd anglegw | cut -d: -f1,3,6)"

mkdir -p "$work/use" && cd "$work/use"
/usr/bin/anglegw simulate --motion sine --duration 2 --output in.log > /dev/null
/usr/bin/anglegw run --config /etc/anglegw/gateway.toml --dbc /usr/share/anglegw/dbc/anglegw.dbc --replay in.log \
  --output out.log --no-persist 2> run.err || { cat run.err; fail "run --replay with the installed config"; }
frames=$(/usr/bin/anglegw dbc decode /usr/share/anglegw/dbc/anglegw.dbc out.log | grep -c '"ANGLE_OUT"' || true)
[ "$frames" -ge 1900 ] || fail "only $frames ANGLE_OUT frames from the installed gateway"
ok "the installed gateway replayed 2 s from $work/use: $frames ANGLE_OUT frames"
# The installed OEM examples reach the installed DBCs by their relative paths.
for example in /usr/share/anglegw/configs/roles-*.toml; do
  /usr/bin/anglegw run --config "$example" --calib "$work/use/oem.json" --replay in.log --output oem.log 2> oem.err ||
    { cat oem.err; fail "run --config $example from $work/use"; }
done
ok "every installed OEM example replayed from $work/use"
# The installed Python package, from outside the tree, with Debian's interpreter.
(cd "$work/use" && env -u PYTHONPATH /usr/bin/python3 -c "
import anglegw
assert anglegw.__file__.startswith('/usr/lib/python3/dist-packages/anglegw/'), anglegw.__file__
db = anglegw.Database.load('/usr/share/anglegw/dbc/anglegw.dbc')
log = anglegw.read_log('out.log')
assert len(log) >= 1900, len(log)
print(len(db.messages))
") > py.out 2> py.err || { cat py.err; fail "import anglegw from the package"; }
ok "the installed Python package reads the installed DBC and the replay's log"

verify_err=$(systemd-analyze verify /lib/systemd/system/anglegw.service 2>&1 >/dev/null || true)
[ -z "$verify_err" ] || fail "systemd-analyze verify anglegw.service: $verify_err"
ok "systemd-analyze verify: clean"

# 6. Purge leaves the machine as it was.
cd /
"${sudo_cmd[@]}" dpkg --purge anglegw > "$work/purge.log" 2>&1 || { cat "$work/purge.log"; fail "dpkg --purge"; }
installed_by_us=0
[ ! -e /usr/bin/anglegw ] && [ ! -e /etc/anglegw ] && [ ! -e /var/lib/anglegw ] || fail "files left after purge"
! getent passwd anglegw > /dev/null || fail "user anglegw left after purge"
ok "purged: no files, no user left"
