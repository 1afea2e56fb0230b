//! Two measurements of the batch driver, in one run:
//! 1. iterations of a 10-load curve (10 MPa to 1 GPa, log-spaced), warm-started
//!    from the previous load against cold starts, elastic and capped;
//! 2. wall time of 8 independent 256^2 cases (8 surfaces, one load each) on
//!    2 threads against 1 (best of 3 alternating runs each).
//!
//! `cargo run --release --example batch_scaling`

use std::sync::Mutex;
use std::time::Instant;

use asperity::batch::{Plan, ResultsDir, RunOptions, Shard, Silent, run};
use asperity::io::write_float_tiff;
use asperity::surface::synthetic::{SelfAffine, self_affine, with_rms_slope};

fn write_surfaces(dir: &std::path::Path, count: usize, n: usize) {
    for k in 0..count {
        let dx = 1e-4 / n as f64;
        let z = with_rms_slope(self_affine(&SelfAffine::square(n, 0.8, k as u64 + 1)), dx, dx, 0.1);
        let f = std::fs::File::create(dir.join(format!("s{k}.tiff"))).unwrap();
        write_float_tiff(f, &z, Some((dx, dx))).unwrap();
    }
}

fn batch(dir: &std::path::Path, manifest: &str, jobs: usize, out: &str) -> (f64, Vec<asperity::batch::ResultRow>) {
    let path = dir.join("m.toml");
    std::fs::write(&path, manifest).unwrap();
    let plan = Plan::from_file(&path).unwrap();
    let out = dir.join(out);
    let _ = std::fs::remove_dir_all(&out);
    let sink = Mutex::new(ResultsDir::open(&out).unwrap());
    let t = Instant::now();
    run(&plan, &sink, &RunOptions { jobs, shard: Shard::ALL, memory_budget: None, force: false }, &Silent).unwrap();
    let secs = t.elapsed().as_secs_f64();
    (secs, sink.into_inner().unwrap().finish(&plan.case_keys()).unwrap())
}

fn main() {
    let dir = tempfile::tempdir().unwrap();
    write_surfaces(dir.path(), 8, 256);
    println!("cores: {}", std::thread::available_parallelism().map_or(1, |n| n.get()));

    println!("\n1. 10-load curve on s0.tiff (256^2, H 0.8, rms slope 0.1, E* 100 GPa), total iterations");
    println!("{:>22} {:>8} {:>8} {:>6}", "case", "cold", "warm", "ratio");
    for (label, pmax, periodic) in [
        ("elastic, non-periodic", "", false),
        ("capped, non-periodic", "pmax = \"3GPa\"\n", false),
        ("elastic, periodic", "", true),
        ("capped, periodic", "pmax = \"3GPa\"\n", true),
    ] {
        let m = |warm: bool| {
            format!(
                "[material]\nmodulus = \"100GPa\"\n{pmax}[solver]\nperiodic = {periodic}\nwarm_start = {warm}\n\
                 [loads]\npressures = {{ from = \"10MPa\", to = \"1GPa\", count = 10 }}\n[[surface]]\npath = \"s0.tiff\"\n"
            )
        };
        let iterations = |rows: &[asperity::batch::ResultRow]| rows.iter().map(|r| r.case.iterations).sum::<usize>();
        let cold = iterations(&batch(dir.path(), &m(false), 1, "cold").1);
        let warm = iterations(&batch(dir.path(), &m(true), 1, "warm").1);
        println!("{label:>22} {cold:>8} {warm:>8} {:>6.2}", cold as f64 / warm as f64);
    }

    println!("\n2. 8 independent 256^2 cases (one load each, non-periodic, capped), wall time");
    let m = "[material]\nmodulus = \"100GPa\"\npmax = \"3GPa\"\n[loads]\npressures = [\"100MPa\"]\n[[surface]]\npath = \"s*.tiff\"\n";
    let (mut one, mut two) = (f64::INFINITY, f64::INFINITY);
    for _ in 0..3 {
        one = one.min(batch(dir.path(), m, 1, "one").0);
        two = two.min(batch(dir.path(), m, 2, "two").0);
    }
    println!("1 thread {one:.3} s, 2 threads {two:.3} s, speed-up {:.2}", one / two);
}
