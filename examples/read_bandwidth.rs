//! Memory read bandwidth of this machine, for comparison with the passes
//! over the nodes: the best of 20 sums over 32 MiB of f64 (four 8 MiB arrays,
//! the size of the solver's arrays at 1024^2), on one thread and split over
//! two, each sum in 8 independent lanes so that it waits on memory rather
//! than on its own additions.
//!
//! `cargo run --release --example read_bandwidth`

use std::time::Instant;

/// Sum of `v` in 8 lanes.
fn sum(v: &[f64]) -> f64 {
    let mut lanes = [0.0; 8];
    for c in v.chunks_exact(8) {
        for k in 0..8 {
            lanes[k] += c[k];
        }
    }
    lanes.iter().sum::<f64>() + v.chunks_exact(8).remainder().iter().sum::<f64>()
}

fn main() {
    let n = 4 << 20;
    let data: Vec<f64> = (0..n).map(|i| (i % 1000) as f64).collect();
    let (mut one, mut two, mut check) = (f64::INFINITY, f64::INFINITY, 0.0);
    for _ in 0..20 {
        let clock = Instant::now();
        check += sum(&data);
        one = one.min(clock.elapsed().as_secs_f64());
        let clock = Instant::now();
        let (a, b) = data.split_at(n / 2);
        let (x, y) = std::thread::scope(|s| {
            let h = s.spawn(|| sum(a));
            let y = sum(b);
            (h.join().expect("summing thread"), y)
        });
        check += x + y;
        two = two.min(clock.elapsed().as_secs_f64());
    }
    let gb = (n * 8) as f64 / 1e9;
    println!("read bandwidth: {:.1} GB/s on one thread, {:.1} GB/s on two (checksum {check:e})", gb / one, gb / two);
}
