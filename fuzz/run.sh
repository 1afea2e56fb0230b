#!/usr/bin/env bash
# Usage: fuzz/run.sh [SECONDS [TARGET...]]
# Runs each fuzz target (default: all of them) for SECONDS (default 600) on the
# seed corpora, one after the other; prints each target's executions and
# whether it crashed.
# cargo-fuzz on the stable toolchain: RUSTC_BOOTSTRAP=1, no sanitizer (the
# crate has no unsafe code; panics, hangs and runaway memory are what count).
set -uo pipefail
seconds="${1:-600}"
shift || true
targets=("$@")
[[ ${#targets[@]} -gt 0 ]] || targets=(tiff ascii xyz gsf x3p sur nanoscope gwy opd opdx ibw nid wsxm frt plu plux metropro sdf al3d mi bcr tmd netcdf manifest)
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
cd "$here/.."
command -v cargo-fuzz >/dev/null || cargo install cargo-fuzz --locked
cargo run --release --quiet --example fuzz_seeds
cd "$here"
mkdir -p logs
status=0
for t in "${targets[@]}"; do
    RUSTC_BOOTSTRAP=1 cargo fuzz run --sanitizer none "$t" -- \
        -max_total_time="$seconds" -timeout=10 -rss_limit_mb=4096 -print_final_stats=1 \
        > "logs/$t.log" 2>&1
    rc=$?
    runs=$(grep -o 'stat::number_of_executed_units: *[0-9]*' "logs/$t.log" | grep -o '[0-9]*$' | tail -1)
    crashes=$(ls artifacts/"$t" 2>/dev/null | wc -l)
    echo "$t: exit $rc, ${runs:-?} executions in ${seconds} s, ${crashes} crash files"
    [[ $rc -eq 0 && $crashes -eq 0 ]] || status=1
done
exit $status
