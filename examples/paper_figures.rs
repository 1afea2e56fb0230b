//! Recomputes the four figures of the paper and writes their pressure
//! profiles (elastic, capped, and the elastic reference) to
//! `docs/figures/<name>.svg` and `.png`, with a summary table on stdout.
//!
//! `cargo run --release --example paper_figures` (`just paper-figures`)

use asperity::export::plots::{Axis, Plot, Series, Unit, palette, to_canvas, to_svg};
use asperity::reference::figures::{cases, run};

fn main() {
    let out = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("docs/figures");
    std::fs::create_dir_all(&out).expect("docs/figures");
    println!(
        "| figure | load (N) | reference contact radius (mm) | elastic radius (mm) | elastic deviation | capped radius (mm) | capped max (GPa) |"
    );
    println!("|---|---|---|---|---|---|---|");
    for case in cases() {
        let p = run(&case).expect("solve");
        let mm = |x: f64| x * 1e3;
        let mut series = Vec::new();
        if let (Some(e), Some(r)) = (&p.elastic, &p.reference) {
            series.push(Series {
                label: "elastic, asperity".into(),
                points: p.x.iter().zip(e).map(|(&x, &v)| (mm(x), v)).collect(),
                colour: palette(0),
                dashed: false,
                markers: true,
            });
            series.push(Series {
                label: "elastic, exact (Sneddon)".into(),
                points: p.x.iter().zip(r).map(|(&x, &v)| (mm(x), v)).collect(),
                colour: [0, 0, 0],
                dashed: true,
                markers: false,
            });
        }
        for (k, (c, w)) in p.capped.iter().zip(&case.loads).enumerate() {
            series.push(Series {
                label: format!("capped, W = {w} N"),
                points: p.x.iter().zip(c).map(|(&x, &v)| (mm(x), v)).collect(),
                colour: palette(k + 1),
                dashed: false,
                markers: false,
            });
        }
        let plot = Plot::single(
            case.title.clone(),
            Axis { quantity: "x through the centre".into(), unit: Unit::Stated("mm".into()), log: false, range: None },
            Axis { quantity: "pressure".into(), unit: Unit::Prefixed("Pa".into()), log: false, range: None },
            series,
        );
        std::fs::write(out.join(format!("{}.svg", case.name)), to_svg(&plot)).expect("svg");
        std::fs::write(out.join(format!("{}.png", case.name)), to_canvas(&plot).png()).expect("png");
        for (k, (w, c)) in case.loads.iter().zip(&p.capped).enumerate() {
            let last = k + 1 == case.loads.len();
            let fmt = |v: Option<f64>, f: &dyn Fn(f64) -> String| v.map_or(String::new(), f);
            println!(
                "| {} | {w} | {} | {} | {} | {:.3} | {:.3} |",
                case.name,
                if last { fmt(p.reference_radius, &|x| format!("{:.4}", mm(x))) } else { String::new() },
                if last { fmt(p.elastic_radius, &|x| format!("{:.4}", mm(x))) } else { String::new() },
                if last { fmt(p.deviation, &|x| format!("{:.2} %", 100.0 * x)) } else { String::new() },
                mm(p.capped_radius[k]),
                c.iter().cloned().fold(0.0, f64::max) / 1e9
            );
        }
    }
}
