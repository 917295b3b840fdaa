#!/usr/bin/env bash
# Runs each fuzz target for SECONDS seconds, one after another, and prints executions per second.
#
#   fuzz/run.sh SECONDS [TARGET...]      (targets: obj ply stl gltf bake; default: all five)
#
# Builds with cargo-fuzz (libFuzzer + AddressSanitizer, optimized, debug assertions and overflow
# checks on). cargo-fuzz passes nightly-only flags (-Zsanitizer=address); the project has only
# the stable toolchain, so RUSTC_BOOTSTRAP=1 lets stable rustc accept them. The corpus lives in
# fuzz/corpus/<target> (ignored by git) and is seeded from small generated files on first use
# (fuzz/examples/seed.rs). Logs go to fuzz/logs/<target>.log; crashes to fuzz/artifacts/<target>/.
# Exits non-zero if any target found a crash.
set -euo pipefail
cd "$(dirname "$0")"

seconds=${1:?usage: fuzz/run.sh SECONDS [TARGET...]}
shift
if [ $# -gt 0 ]; then targets=("$@"); else targets=(obj ply stl gltf bake); fi

export RUSTC_BOOTSTRAP=1
if ! cargo fuzz --version >/dev/null 2>&1; then
    echo "run.sh: installing cargo-fuzz" >&2
    cargo install cargo-fuzz --version '^0.13' --locked
fi

mkdir -p logs corpus
for t in "${targets[@]}"; do
    if [ -z "$(ls -A "corpus/$t" 2>/dev/null)" ]; then
        cargo run --quiet --release --example seed -- corpus # seeds every target at once
        break
    fi
done
cargo fuzz build
status=0
# One fuzzing process at a time: the machine is shared.
printf '%-6s %10s %14s %10s %8s %s\n' target "wall s" executions "exec/s" corpus result
for t in "${targets[@]}"; do
    log="logs/$t.log"
    start=$(date +%s)
    set +e
    cargo fuzz run "$t" "corpus/$t" -- \
        -max_total_time="$seconds" -dict="dicts/$t.dict" -max_len=65536 -timeout=10 \
        -rss_limit_mb=2048 -print_final_stats=1 -close_fd_mask=1 >"$log" 2>&1
    rc=$?
    set -e
    wall=$(( $(date +%s) - start ))
    execs=$(grep -o 'stat::number_of_executed_units: *[0-9]*' "$log" | grep -o '[0-9]*$' | tail -1)
    rate=$(grep -o 'stat::average_exec_per_sec: *[0-9]*' "$log" | grep -o '[0-9]*$' | tail -1)
    files=$(ls "corpus/$t" | wc -l)
    result=clean
    if [ $rc -ne 0 ]; then result="CRASH (exit $rc, see $log and artifacts/$t/)"; status=1; fi
    printf '%-6s %10s %14s %10s %8s %s\n' "$t" "$wall" "${execs:-?}" "${rate:-?}" "$files" "$result"
done
# The targets' private input folders (obscura-fuzz-<pid>, made by obscura_fuzz::input_folder).
find "${TMPDIR:-/tmp}" -maxdepth 1 -name 'obscura-fuzz-*' -user "$(id -u)" -exec rm -rf {} + 2>/dev/null || true
exit $status
