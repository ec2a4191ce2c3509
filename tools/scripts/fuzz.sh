#!/usr/bin/env bash
# Builds the libFuzzer targets (clang, ASan + UBSan, build-fuzz/) and runs each from its seed
# corpus for its share of a time budget. A fuzzer uses one core: the targets run side by side,
# as many at a time as there are cores (largest share first), each for its whole share, so
# the wall time is about SECONDS_TOTAL / cores (30 s for the default 60 on 2 cores).
#   tools/scripts/fuzz.sh [SECONDS_TOTAL]     default 60 s in all: half to fuzz_config (yaml-cpp makes it
#                                     ~100x slower per input than the others), a quarter each
#   OBSLOC_FUZZ_TARGETS="config ..."  a subset (names without the fuzz_ prefix)
#   OBSLOC_FUZZ_BUILD_DIR=dir         default build-fuzz
#   OBSLOC_FUZZ_JOBS=n                targets at a time (default: nproc; 1 runs them one by one)
# The working corpus is a temporary copy (tests/fuzz/corpus/ only grows by deliberate
# commits). A crash, leak, timeout or failed property fails the script; the input is kept in
# fuzz-crashes/<target>/. Once fixed, copy it to tests/fuzz/regressions/<target>/: obsloc_tests
# replays those files on every build (FuzzInputs.*), with or without clang.
# Prints the executions run per target; the summary also goes to $build_dir/fuzz-summary.txt.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
cd "$root"

total="${1:-60}"
targets=(${OBSLOC_FUZZ_TARGETS:-config flight_csv lcm_decode})
build_dir="${OBSLOC_FUZZ_BUILD_DIR:-build-fuzz}"
weight() { [ "$1" = config ] && echo 2 || echo 1; }
weights=0
for t in "${targets[@]}"; do weights=$(( weights + $(weight "$t") )); done

if [ ! -f "$build_dir/CMakeCache.txt" ]; then
  cmake -S . -B "$build_dir" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo \
    -DCMAKE_CXX_COMPILER=clang++ -DOBSLOC_FUZZ=ON ${OBSLOC_CMAKE_ARGS:-}
fi
cmake --build "$build_dir" --parallel "$(nproc)" --target $(printf 'fuzz_%s ' "${targets[@]}")

work="$(mktemp -d "${TMPDIR:-/tmp}/obsloc-fuzz.XXXXXX")"
trap 'rm -rf "$work"' EXIT
summary="$build_dir/fuzz-summary.txt"
printf '%-18s %8s %12s %10s %8s  %s\n' target seconds executions exec/s corpus result > "$summary"
fuzz_one() {  # fuzz_one TARGET SHARE: runs in the background; exit code in $work/fuzz_TARGET.rc
  local name="fuzz_$1" share="$2" rc=0
  local corpus="$work/$name" log="$work/$name.log"
  local extra=() dict=()
  [ -d "tests/fuzz/regressions/$name" ] && extra+=("tests/fuzz/regressions/$name")
  [ -f "tests/fuzz/$name.dict" ] && dict+=("-dict=tests/fuzz/$name.dict")
  "$build_dir/bin/$name" -max_total_time="$share" -print_final_stats=1 -timeout=10 \
    -rss_limit_mb=2048 -max_len=8192 "${dict[@]}" \
    -artifact_prefix="fuzz-crashes/$name/" "$corpus" "${extra[@]}" > "$log" 2>&1 || rc=$?
  echo "$rc" > "$work/$name.rc"
}
share_of() {
  local share=$(( total * $(weight "$1") / weights ))
  [ "$share" -ge 1 ] && echo "$share" || echo 1
}
jobs_max="${OBSLOC_FUZZ_JOBS:-$(nproc)}"
for t in $(for t in "${targets[@]}"; do echo "$(weight "$t") $t"; done | sort -s -rn -k1,1 | cut -d' ' -f2); do
  name="fuzz_$t"
  mkdir -p "$work/$name" "fuzz-crashes/$name"
  cp tests/fuzz/corpus/"$name"/* "$work/$name"/
  [ "$name" != fuzz_config ] || cp core/config/default.yaml "$work/$name"/  # the default is a seed too
  while [ "$(jobs -rp | wc -l)" -ge "$jobs_max" ]; do wait -n || true; done
  echo "fuzz: $name for $(share_of "$t") s"
  fuzz_one "$t" "$(share_of "$t")" &
done
wait
failed=0
for t in "${targets[@]}"; do
  name="fuzz_$t"
  corpus="$work/$name"
  log="$work/$name.log"
  share=$(share_of "$t")
  rc=$(cat "$work/$name.rc" 2>/dev/null || echo "?")
  execs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$log" | tail -1)
  rate=$(sed -n 's/^stat::average_exec_per_sec: *//p' "$log" | tail -1)
  size=$(find "$corpus" -type f | wc -l)
  result=ok
  if [ "$rc" != 0 ]; then
    result="FAILED (exit $rc)"
    failed=1
    grep -E "ERROR|runtime error|property failed|unexpected exception|Test unit written|SUMMARY" \
      "$log" | head -20 || true
    echo "fuzz: $name failed; full log: fuzz-crashes/$name/last.log; input(s) in fuzz-crashes/$name/"
    cp "$log" "fuzz-crashes/$name/last.log"
  fi
  printf '%-18s %8s %12s %10s %8s  %s\n' "$name" "$share" "${execs:-?}" "${rate:-?}" "$size" \
    "$result" >> "$summary"
done
cat "$summary"
exit "$failed"
