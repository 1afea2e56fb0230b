//! The integration tests, one binary (one link of the crate): the command
//! line end to end, analytic solutions, the certified references, the
//! shared samples. `cargo test --test it MODULE::` runs one module.

mod common;

mod approach;
mod batch;
mod cli;
mod export;
mod hard_cases;
mod hertz;
mod line_contact;
mod paper_figures;
mod reference;
mod reliability;
mod robustness;
mod samples;
mod stress;
mod westergaard;
