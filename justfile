# Everyday recipes. `cargo install just --locked` to get `just`.

# Run every test (analytic, reference rows, CLI, the shared samples) and the Python package's.
test:
    cargo test --release -- --include-ignored
    python3 -m venv .venv && .venv/bin/pip install --quiet ./python pytest && .venv/bin/pytest -q python/tests

# Formatting and lints, as CI checks them.
lint:
    cargo fmt --all -- --check
    cargo clippy --all-targets -- -D warnings

# Benchmarks (divan): convolution and solves at 256^2..1024^2; readers.
bench:
    cargo bench

# Time per CG iteration against the time of its FFT convolutions.
iteration-cost *SIZES:
    cargo run --release --example iteration_cost -- {{SIZES}}

# perf profile of one 1024^2 solve, by stage (needs perf; FLAGS default --periodic).
profile *FLAGS:
    bash bench/profile target/profile {{FLAGS}}

# Side-by-side run against ContactMechanics and Tamaas (makes bench/.venv on first use).
compare *ARGS:
    bash bench/compare {{ARGS}}

# Robustness sweep of the capped solver over seeded surfaces, loads and caps.
sweep N="128" SEEDS="6":
    cargo run --release --example robustness_sweep -- {{N}} {{SEEDS}}

# The README's main command: a batch over the example surfaces.
demo:
    cargo run --release -- batch data/example.toml -o results

# Regenerate the example surfaces in data/ (data/README.md).
data:
    cargo run --release -- generate -o data/rough-256.tiff --grid 256 --pixel-size 0.4um --hurst 0.8 --rms-slope 0.1 --seed 2024
    cargo run --release -- generate -o data/rough-256-h05.tiff --grid 256 --pixel-size 0.4um --hurst 0.5 --rms-slope 0.2 --seed 11
    cargo run --release -- generate -o data/rough-128-h08.tiff --grid 128 --pixel-size 0.8um --hurst 0.8 --rms-slope 0.1 --seed 5
    cargo run --release -- generate -o data/rough-64.txt --grid 64 --pixel-size 1um --hurst 0.8 --rms-slope 0.1 --seed 7

# The paper's four figures (docs/figures/, docs/paper-figures.md).
paper-figures:
    cargo run --release --example paper_figures

# The two pictures the README shows, from the example batch.
readme-pictures:
    cargo run --release -- batch data/example.toml -o results
    cp results/plots/area.png docs/figures/example-area.png
    cp results/maps/rough-256.tiff/100MPa/contact.png docs/figures/example-contact.png

# Fuzz every reader and the manifest parser for SECONDS each (fuzz/run.sh).
fuzz SECONDS="600":
    bash fuzz/run.sh {{SECONDS}}
