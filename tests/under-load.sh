#!/usr/bin/env bash
# The README's test command with both cores hogged: which tests fail only
# under load?
#
#   bash tests/under-load.sh                      # an unloaded run, then a loaded one
#   bash tests/under-load.sh --baseline FILE      # FILE: the log of an unloaded run already made
#
# The loaded run starts `stress-ng --cpu N` (N = the machine's cores, each
# worker at the tests' own priority) before the test command and stops it
# after; the unloaded run is the same command without it. Both logs go to
# target/under-load/, and the report (each test that failed only under load,
# those that failed in both, and each run's wall time) is printed and written
# to target/under-load/report.txt. It installs stress-ng (a Debian package)
# when it is missing.
#
# Exit status: 0 when no test failed only under load, 1 otherwise.
set -euo pipefail
cd "$(dirname "$0")/.."

baseline=""
while [ $# -gt 0 ]; do
  case "$1" in
    --baseline) baseline="$2"; shift 2 ;;
    -h|--help) sed -n '2,16p' "$0" | sed 's/^# \{0,1\}//'; exit 0 ;;
    *) echo "under-load.sh: unknown argument '$1' (see --help)" >&2; exit 2 ;;
  esac
done
if [ -n "$baseline" ] && [ ! -r "$baseline" ]; then
  echo "under-load.sh: --baseline $baseline: no such readable file" >&2
  exit 2
fi

# The README's test command, word for word.
test_command=(cargo test --release --workspace --lib --bins --tests --no-fail-fast)

if ! command -v stress-ng >/dev/null 2>&1; then
  echo "installing stress-ng (Debian)"
  apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq stress-ng >/dev/null
fi

out=target/under-load
mkdir -p "$out"
cores="$(nproc)"

# Runs the test command into log $1; prints its wall time in seconds.
run_tests() {
  local log="$1" started=$SECONDS
  "${test_command[@]}" >"$log" 2>&1 || true
  echo $((SECONDS - started))
}

# The names of the tests that failed in log $1, one a line, sorted.
failed_tests() {
  grep -E '^test .* \.\.\. FAILED$' "$1" | sed -E 's/^test (.*) \.\.\. FAILED$/\1/' | sort -u || true
}

# "N passed, N failed" over every test binary of log $1.
totals() {
  awk '/^test result:/ {p += $4; f += $6} END {printf "%d passed, %d failed", p, f}' "$1"
}

# Build first, unloaded, so the loaded run measures the tests and not the compiler.
echo "building the test binaries"
cargo test --release --workspace --lib --bins --tests --no-run -q

if [ -z "$baseline" ]; then
  baseline="$out/unloaded.log"
  echo "unloaded run: ${test_command[*]}"
  unloaded_s="$(run_tests "$baseline")"
else
  unloaded_s="(given)"
fi

echo "loaded run: stress-ng --cpu $cores, then ${test_command[*]}"
stress-ng --cpu "$cores" --timeout 3h --quiet &
hog=$!
trap 'kill "$hog" 2>/dev/null || true; wait "$hog" 2>/dev/null || true' EXIT
sleep 2
kill -0 "$hog" 2>/dev/null || { echo "stress-ng did not start" >&2; exit 1; }
loaded_s="$(run_tests "$out/loaded.log")"
kill "$hog" 2>/dev/null || true
wait "$hog" 2>/dev/null || true
trap - EXIT

only_loaded="$(comm -13 <(failed_tests "$baseline") <(failed_tests "$out/loaded.log"))"
both="$(comm -12 <(failed_tests "$baseline") <(failed_tests "$out/loaded.log"))"
{
  echo "under-load report, $(date -u +%Y-%m-%dT%H:%MZ), $(nproc) cores, $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2- | sed 's/^ *//')"
  echo "hog: stress-ng --cpu $cores (one busy worker per core, the tests' priority)"
  echo "unloaded: $(totals "$baseline"), ${unloaded_s} s ($baseline)"
  echo "loaded:   $(totals "$out/loaded.log"), ${loaded_s} s ($out/loaded.log)"
  echo "failed only under load: ${only_loaded:-none}"
  echo "failed in both runs: ${both:-none}"
} | tee "$out/report.txt"
for test in $only_loaded; do
  echo
  echo "--- $test, under load:"
  grep -A6 -F -e "---- $test stdout ----" "$out/loaded.log" | grep -E "panicked|^\s" | head -8 || true
done
[ -z "$only_loaded" ]
