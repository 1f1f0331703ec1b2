#!/usr/bin/env bash
# Runs the libFuzzer targets that scripts/sanitize.sh builds (clang, AddressSanitizer and
# UndefinedBehaviorSanitizer), each for a given time, two at a time. Each target starts from its
# seed (the one the deterministic mutation test uses) and the corpus kept from earlier runs in
# build-sanitize/fuzz/corpus/<parser>; an input that crashes one is kept in
# build-sanitize/fuzz/crashes/<parser>/ and the run ends non-zero. A summary line per target
# (runs, coverage, corpus size, outcome) is appended to build-sanitize/fuzz/summary.txt.
#   scripts/fuzz.sh [seconds] [parser...]      (default: 600 s, every parser)
# Reproduce a crash: build-sanitize/fuzz/mvpose_fuzz_<parser> build-sanitize/fuzz/crashes/<parser>/crash-*
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
build=${MVPOSE_SANITIZE_BUILD_DIR:-$root/build-sanitize}
seconds=${1:-600}
shift || true
fuzz="$build/fuzz"
if [[ ! -d "$fuzz" ]]; then
  echo "fuzz: no $fuzz: run scripts/sanitize.sh first" >&2
  exit 2
fi
parsers=("$@")
if ((${#parsers[@]} == 0)); then
  for target in "$fuzz"/mvpose_fuzz_*; do parsers+=("${target##*/mvpose_fuzz_}"); done
fi

source "$root/scripts/lib/sanitizer_env.sh"

run_one() {
  local parser=$1 target="$fuzz/mvpose_fuzz_$1"
  local corpus="$fuzz/corpus/$parser" crashes="$fuzz/crashes/$parser" log="$fuzz/logs/$parser.log"
  mkdir -p "$corpus" "$crashes" "$fuzz/logs"
  MVPOSE_FUZZ_SEED_DIR="$corpus" "$target" >/dev/null 2>&1 || {
    echo "$parser: no seed (its fixture in ../shared is absent?)"
    return 0
  }
  # -timeout: an input parsed for 10 s counts as a hang; -rss_limit_mb: memory is a failure too.
  local status=0 start=$SECONDS
  "$target" -max_total_time="$seconds" -timeout=10 -rss_limit_mb=4096 -print_final_stats=1 \
    -artifact_prefix="$crashes/" "$corpus" >"$log" 2>&1 || status=$?
  local runs coverage
  runs=$(grep -o 'stat::number_of_executed_units: *[0-9]*' "$log" | grep -o '[0-9]*$' || echo "?")
  coverage=$(grep -o 'cov: [0-9]*' "$log" | tail -1 | grep -o '[0-9]*' || echo "?")
  local outcome="no failure"
  ((status != 0)) && outcome="FAILED (exit $status; $(ls "$crashes" | tr '\n' ' '))"
  echo "$parser: $((SECONDS - start)) s, $runs inputs, coverage $coverage edges, corpus $(ls "$corpus" | wc -l), $outcome"
  return "$status"
}

# Each invocation appends its lines under a dated heading.
echo "# $(date -u '+%Y-%m-%d %H:%M UTC'), $(nproc) cores: ${parsers[*]}" >>"$fuzz/summary.txt"
failed=0
running=0
for parser in "${parsers[@]}"; do
  run_one "$parser" >>"$fuzz/summary.txt" &
  running=$((running + 1))
  if ((running == 2)); then
    wait -n || failed=1
    running=$((running - 1))
  fi
done
while ((running > 0)); do
  wait -n || failed=1
  running=$((running - 1))
done
tail -n $((${#parsers[@]} + 1)) "$fuzz/summary.txt"
exit "$failed"
