# Everyday recipes. `cargo install just --locked` to get `just`.

# Run every test (analytic, reference rows, CLI).
test:
    cargo test

# Formatting and lints, as CI checks them.
lint:
    cargo fmt --all -- --check
    cargo clippy --all-targets -- -D warnings

# Benchmarks (divan): convolution and solves at 256^2..1024^2; readers.
bench:
    cargo bench

# Time per CG iteration against the time of its FFT convolutions.
iteration-cost:
    cargo run --release --example iteration_cost

# Side-by-side run against ContactMechanics (makes bench/.venv on first use).
compare *ARGS:
    bash bench/compare_contactmechanics.sh {{ARGS}}

# Robustness sweep of the capped solver over seeded surfaces, loads and caps.
sweep N="128" SEEDS="6":
    cargo run --release --example robustness_sweep -- {{N}} {{SEEDS}}

# The README's main command.
demo:
    cargo run --release -- solve data/rough-256.tiff --modulus 100GPa --pmax 3GPa --pressure 10MPa --pressure 100MPa --pressure 1GPa --periodic

# Regenerate the example surfaces in data/.
data:
    cargo run --release --example make_data
