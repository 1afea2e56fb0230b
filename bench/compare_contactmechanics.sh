#!/usr/bin/env bash
# Side-by-side run of asperity and ContactMechanics on the same generated surfaces and loads.
# Makes bench/.venv with ContactMechanics on first use, builds asperity in release, then runs
# bench/compare_contactmechanics.py (pass --help for its options).
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
root="$(dirname "$here")"
venv="$here/.venv"
if [[ ! -x "$venv/bin/python" ]]; then
    python3 -m venv "$venv"
    "$venv/bin/pip" install --quiet contactmechanics tifffile
fi
cargo build --release --quiet --manifest-path "$root/Cargo.toml"
exec "$venv/bin/python" "$here/compare_contactmechanics.py" --asperity "$root/target/release/asperity" "$@"
