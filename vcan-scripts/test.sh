#!/usr/bin/env bash
# The README's test command: every test of the project, as CI runs it.
#   1. install missing Debian packages
#   2. `ci` preset (gcc, -Werror): every target built, unit tests natively, the Python package's
#      pytest suite (/usr/bin/python3 -m pytest python/tests, on build/ci), the Debian package
#      built from it (cpack), checked, installed and purged
#   3. `asan` preset (clang ASan+UBSan): unit tests natively, each fuzzer for FUZZ_SECONDS
#   3b. `tsan` preset (clang ThreadSanitizer): the targets of the threaded tests only (unit_gateway:
#      the store writer's thread beside the gateway), and those tests
#   4. `ubsan` preset (clang UBSan): vcan tests on vcan (native, or inside User-Mode Linux, where
#      ASan cannot map its shadow memory)
# VCAN_PRESETS="ci ubsan" runs the vcan tests from the gcc build too.
# Exits non-zero on any failure and prints the total time.
set -uo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
cd "$root"
start=$(date +%s)
fuzz_seconds=${FUZZ_SECONDS:-60}
jobs=${JOBS:-$(nproc)}
logs=$(mktemp -d /tmp/anglegw-test.XXXXXX)
failures=()
passed_total=0 failed_total=0 skipped_total=0

step() { printf '\n=== %s (%ds)\n' "$1" $(( $(date +%s) - start )); }

bash vcan-scripts/install-deps.sh || { echo "test.sh: installing dependencies failed" >&2; exit 3; }

launcher=()
command -v ccache >/dev/null && launcher=(-DCMAKE_CXX_COMPILER_LAUNCHER=ccache)
export CCACHE_BASEDIR=$root  # relative paths in the cache key: clean clones elsewhere hit the cache too
# The CI presets precompile headers; ccache may reuse them only with these relaxations.
export CCACHE_SLOPPINESS=pch_defines,time_macros,include_file_mtime,include_file_ctime
vcan_presets=${VCAN_PRESETS:-ubsan}

build() {  # build PRESET [TARGETS...]
  local preset=$1; shift
  local targets=()
  [ $# -gt 0 ] && targets=(--target "$@")
  cmake --preset "$preset" "${launcher[@]}" > "$logs/configure-$preset.log" 2>&1 \
    || { cat "$logs/configure-$preset.log"; return 1; }
  cmake --build --preset "$preset" -j "$jobs" "${targets[@]}" 2>&1 | tail -n 40 | grep -v '^\[' ; return "${PIPESTATUS[0]}"
}

run_ctest() {  # run_ctest NAME [prefix command...] -- CTEST ARGS
  local name=$1; shift
  local prefix=()
  while [ "$1" != "--" ]; do prefix+=("$1"); shift; done; shift
  "${prefix[@]}" ctest "$@" --output-on-failure 2>&1 | tee "$logs/$name.log"
  local rc=${PIPESTATUS[0]}
  local summary
  summary=$(grep -E 'tests passed, [0-9]+ tests? failed out of [0-9]+' "$logs/$name.log" | tail -n 1)
  if [ -z "$summary" ]; then
    echo "test.sh: $name: ctest printed no summary (no tests ran?)"; failures+=("$name"); return
  fi
  local failed total
  failed=$(sed -E 's/.* ([0-9]+) tests? failed out of ([0-9]+).*/\1/' <<<"$summary")
  total=$(sed -E 's/.* failed out of ([0-9]+).*/\1/' <<<"$summary")
  local skipped
  skipped=$(grep -c -E '\*\*\*Skipped' "$logs/$name.log" || true)
  passed_total=$(( passed_total + total - failed - skipped ))
  failed_total=$(( failed_total + failed ))
  skipped_total=$(( skipped_total + skipped ))
  if [ "$total" -eq 0 ]; then echo "test.sh: $name: no tests found"; failures+=("$name"); fi
  [ "$rc" -eq 0 ] || failures+=("$name")
  check_skips "$name" "$skipped"
}

# A skipped test is a failure: install-deps installs every part the tests use. The one exception is
# a developer's machine without ../shared (never CI), where the corpus tests skip saying so.
check_skips() {  # check_skips NAME SKIPPED [PATTERN of the log's skip lines]
  [ "$2" -gt 0 ] || return 0
  if [ ! -d ../shared/dbc-corpus ] && [ "${CI:-}" != true ]; then
    echo "test.sh: $1: $2 tests skipped: ../shared is missing on this machine"
    return 0
  fi
  echo "test.sh: $1: $2 tests skipped (a skip is allowed only where ../shared is missing, never in CI):"
  grep -E "${3:-\*\*\*Skipped}" "$logs/$1.log" | sed 's/^/  /'
  failures+=("$1-skipped")
}

# The Python package's suite with Debian's interpreter (python3 on PATH may be another one),
# counted in the closing line like the C++ tests; -rs lists every skip with its reason.
run_pytest() {  # run_pytest NAME BUILD_DIR
  local name=$1
  PYTHONDONTWRITEBYTECODE=1 ANGLEGW_BUILD_DIR="$2" /usr/bin/python3 -m pytest python/tests -q -rs \
    -p no:cacheprovider 2>&1 | tee "$logs/$name.log"
  local rc=${PIPESTATUS[0]}
  local summary passed failed skipped
  summary=$(grep -E '[0-9]+ (passed|failed|errors?)' "$logs/$name.log" | tail -n 1)
  if [ -z "$summary" ]; then
    echo "test.sh: $name: pytest printed no summary (no tests ran?)"; failures+=("$name"); return
  fi
  passed=$(grep -oE '[0-9]+ passed' <<<"$summary" | grep -oE '[0-9]+' || echo 0)
  failed=$(( $(grep -oE '[0-9]+ failed' <<<"$summary" | grep -oE '[0-9]+' || echo 0) + \
             $(grep -oE '[0-9]+ errors?' <<<"$summary" | grep -oE '[0-9]+' || echo 0) ))
  skipped=$(grep -oE '[0-9]+ skipped' <<<"$summary" | grep -oE '[0-9]+' || echo 0)
  passed_total=$(( passed_total + passed ))
  failed_total=$(( failed_total + failed ))
  skipped_total=$(( skipped_total + skipped ))
  [ "$passed" -gt 0 ] || { echo "test.sh: $name: no tests passed"; failures+=("$name"); }
  [ "$rc" -eq 0 ] || failures+=("$name")
  check_skips "$name" "$skipped" '^SKIPPED'
}

fuzz_failure_report() {  # the sanitizer's verdict first, then the input that caused it
  grep -m 1 -E '^==[0-9]+==ERROR|^SUMMARY|ERROR: libFuzzer|out-of-memory|timeout after' "$1/log" || true
  grep -E -A 30 '^==[0-9]+==ERROR' "$1/log" | head -n 30
  local artifact
  for artifact in "$1"/crash-* "$1"/leak-* "$1"/timeout-* "$1"/oom-* "$1"/slow-unit-*; do
    [ -f "$artifact" ] || continue
    echo "fuzz input $artifact ($(stat -c %s "$artifact") bytes), base64 (head):"
    head -c 2048 "$artifact" | base64 -w 0; echo
  done
  echo "--- tail of the fuzzer log:"; tail -n 15 "$1/log"
}

step "build: ci preset (gcc, warnings as errors)"
if build ci; then
  step "unit tests (ci, native)"
  run_ctest unit-ci -- --test-dir build/ci -L unit -j "$jobs"
  step "Python package (ci build: pytest)"
  run_pytest python-ci "$root/build/ci"
  step "Debian package (from the ci build: contents, lintian, dpkg -i, purge)"
  run_ctest package-ci -- --test-dir build/ci -L package
  if [[ " $vcan_presets " == *" ci "* ]]; then
    step "vcan tests (ci, on vcan)"
    run_ctest vcan-ci vcan-scripts/vcan-run.sh -- --test-dir build/ci -L vcan
  fi
else
  failures+=("build-ci")
fi

step "build: asan preset (clang, ASan+UBSan, fuzzers)"
if build asan; then
  step "unit tests (asan, native)"
  run_ctest unit-asan -- --test-dir build/asan -L unit -j "$jobs"
  step "fuzzers (asan, ${fuzz_seconds}s each)"
  fuzz_pids=()
  for fuzzer in build/asan/fuzz/*_fuzz; do
    [ -x "$fuzzer" ] || continue
    name=$(basename "$fuzzer")
    work="$logs/fuzz-$name"; mkdir -p "$work/corpus"
    seeds=("$work/corpus")
    [ -d "fuzz/corpus/$name" ] && seeds+=("fuzz/corpus/$name")
    case "$name" in
      dbc_*) [ -d ../shared/dbc-corpus/cantools ] && seeds+=(../shared/dbc-corpus/cantools) ;;
      gateway_config_fuzz) seeds+=(configs sim/configs) ;;
    esac
    ( "$fuzzer" -max_total_time="$fuzz_seconds" -print_final_stats=1 -rss_limit_mb=2048 -max_len=65536 -artifact_prefix="$work/" \
        "${seeds[@]}" > "$work/log" 2>&1 && echo "fuzz $name: ok, $(grep -o 'stat::number_of_executed_units: [0-9]*' "$work/log" | awk '{print $2}') runs" \
      || { echo "fuzz $name: FAILED"; fuzz_failure_report "$work"; exit 1; } ) &
    fuzz_pids+=($!)
  done
  for pid in "${fuzz_pids[@]}"; do wait "$pid" || failures+=("fuzz"); done
  [ ${#fuzz_pids[@]} -gt 0 ] || echo "test.sh: no fuzzers built yet"
else
  failures+=("build-asan")
fi

# The threaded tests: the store writer thread under the gateway (saves, flushes, back-off, reloads,
# commands, the lock). Fork-based kill tests stay out (a forked child of a threaded process is
# outside what ThreadSanitizer follows).
tsan_tests='^([A-Za-z]+/)?(StoreWriter|StoreBudget|StoreLock|Restart|Commands|Reload)[A-Za-z]*\.'
step "build: tsan preset (clang ThreadSanitizer) for the threaded tests"
if build tsan unit_gateway; then
  step "threaded tests (tsan, native)"
  TSAN_OPTIONS="halt_on_error=1 second_deadlock_stack=1" \
    run_ctest unit-tsan -- --test-dir build/tsan -L unit -R "$tsan_tests" -j "$jobs"
else
  failures+=("build-tsan")
fi

if [[ " $vcan_presets " == *" ubsan "* ]]; then
  step "build: ubsan preset (clang, UBSan alone) for the vcan tests"
  if build ubsan vcan_tests anglegw; then
    step "vcan tests (ubsan, on vcan)"
    run_ctest vcan-ubsan vcan-scripts/vcan-run.sh -- --test-dir build/ubsan -L vcan
  else
    failures+=("build-ubsan")
  fi
fi

elapsed=$(( $(date +%s) - start ))
echo
printf 'test.sh: total time %dm%02ds\n' $((elapsed / 60)) $((elapsed % 60))
if [ ${#failures[@]} -gt 0 ]; then
  echo "test.sh: FAILED: ${failures[*]} (logs in $logs)"
  echo "$passed_total passed, $failed_total failed, $skipped_total skipped"
  exit 1
fi
echo "$passed_total passed, $failed_total failed, $skipped_total skipped"
rm -rf "$logs"
