#!/usr/bin/env bash
# Installs every Debian 12 package that the build, tests, demo and benchmarks need.
# Idempotent: quiet and quick when everything is already present.
set -euo pipefail

packages=(
  build-essential cmake ninja-build ccache pkg-config clang clang-tidy clang-format libclang-rt-14-dev
  libeigen3-dev libcli11-dev libtomlplusplus-dev nlohmann-json3-dev libspdlog-dev libfmt-dev
  libgtest-dev libgmock-dev libbenchmark-dev libsystemd-dev
  can-utils user-mode-linux kmod iproute2 python3 python3-canmatrix binutils
  chromium help2man lintian file
  zlib1g-dev libssl-dev python3-can python3-cryptography locales tzdata
  pybind11-dev python3-dev python3-numpy python3-pytest python3-distributed
)

missing=()
for package in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$package" 2>/dev/null | grep -q "install ok installed" || missing+=("$package")
done

sudo_cmd=()
[ "$(id -u)" -ne 0 ] && sudo_cmd=(sudo)
if [ ${#missing[@]} -gt 0 ]; then
  echo "install-deps: installing ${missing[*]}" >&2
  export DEBIAN_FRONTEND=noninteractive
  "${sudo_cmd[@]}" apt-get update -qq
  "${sudo_cmd[@]}" apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
fi

# can-utils' asc2log reads an ASC file's date line through setlocale(LC_TIME, "de_DE") (24-hour
# dates) or "en_US" (am/pm dates); without those locales it warns and dates the log "now".
for locale_name in de_DE en_US; do
  if ! locale -a 2>/dev/null | grep -qx "$locale_name"; then
    echo "install-deps: generating the $locale_name locale" >&2
    "${sudo_cmd[@]}" localedef -i "$locale_name" -f ISO-8859-1 "$locale_name"
  fi
done
