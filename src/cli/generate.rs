//! `asperity generate`: synthetic surfaces written as height maps.

use std::io::Write;
use std::path::PathBuf;

use anyhow::Result;
use clap::Args;

use asperity::batch::write_atomically;
use asperity::io::{write_float_tiff, write_gsf, write_netcdf};
use asperity::reference::{Profile, RoundedCone, RoundedPunch, Sphere};
use asperity::surface::Surface;
use asperity::surface::synthetic::{SelfAffine, self_affine, with_rms_slope};
use asperity::units::format_length;

use asperity::units::Meaning;

use super::{Outcome, plausible, usage};

#[derive(Args, Debug)]
pub struct GenerateArgs {
    /// Output file: .tif/.tiff (float32 with the pixel size), .gsf, .nc (NetCDF as
    /// contact.engineering reads it), or .txt (ASCII matrix with header).
    #[arg(short = 'o', long = "out", value_name = "FILE", value_parser = super::output_file)]
    pub out: PathBuf,
    /// Points, N (square) or NXxNY.
    #[arg(long, value_name = "N|NXxNY", default_value = "256", value_parser = grid)]
    pub grid: (usize, usize),
    /// Pixel size.
    #[arg(long, value_name = "LEN", value_parser = plausible(Meaning::PIXEL_SIZE), default_value = "1um")]
    pub pixel_size: f64,
    /// Hurst exponent H of the self-affine spectrum C(q) ~ q^(-2(1+H)).
    #[arg(long, value_name = "H", default_value_t = 0.8)]
    pub hurst: f64,
    /// Root-mean-square slope (forward differences, periodic) [default: 0.1 unless --rms-height].
    #[arg(long, value_name = "X", conflicts_with = "rms_height")]
    pub rms_slope: Option<f64>,
    /// Root-mean-square height.
    #[arg(long, value_name = "LEN", value_parser = plausible(Meaning::LENGTH))]
    pub rms_height: Option<f64>,
    /// Roll-off wavelength: the spectrum is flat at longer wavelengths [default: half the width].
    #[arg(long, value_name = "LEN", value_parser = plausible(Meaning::LENGTH))]
    pub rolloff: Option<f64>,
    /// Shortest wavelength [default: 4 pixels].
    #[arg(long, value_name = "LEN", value_parser = plausible(Meaning::LENGTH))]
    pub cutoff: Option<f64>,
    /// Seed of the random phases.
    #[arg(long, value_name = "N", default_value_t = 1)]
    pub seed: u64,
    /// Shape: self-affine (rough), sphere, cone (with a rounded tip), punch (flat-ended, with
    /// a rounded edge); the shapes are centred, highest at the centre.
    #[arg(long, value_name = "SHAPE", default_value = "self-affine")]
    pub shape: String,
    /// Sphere radius; the cone's tip radius; the punch's edge rounding radius.
    #[arg(long, value_name = "LEN", value_parser = plausible(Meaning::LENGTH))]
    pub radius: Option<f64>,
    /// Surface slope of the cone (tan of the angle between its surface and the plane).
    #[arg(long, value_name = "X")]
    pub slope: Option<f64>,
    /// Radius of the punch's flat end.
    #[arg(long, value_name = "LEN", value_parser = plausible(Meaning::LENGTH))]
    pub flat_radius: Option<f64>,
}

fn grid(text: &str) -> Result<(usize, usize), String> {
    let parse = |s: &str| s.trim().parse::<usize>().map_err(|_| format!("'{text}' is not N or NXxNY"));
    let (nx, ny) = match text.split_once(['x', 'X']) {
        Some((a, b)) => (parse(a)?, parse(b)?),
        None => (parse(text)?, parse(text)?),
    };
    // Checked: a product that wraps round (2^32 x 2^32 is 0 in 64 bits)
    // would pass any bound.
    let points = nx.checked_mul(ny).filter(|&n| n <= 1 << 28);
    if nx < 2 || ny < 2 || points.is_none() {
        return Err(format!("grid {nx} x {ny}: need at least 2 x 2 and at most 2^28 points"));
    }
    Ok((nx, ny))
}

pub fn run(args: GenerateArgs) -> Result<Outcome> {
    let (nx, ny) = args.grid;
    // The spectrum (16 bytes a point), the heights and their copies, and the file.
    let points =
        nx.checked_mul(ny).ok_or_else(|| usage(format!("grid {nx} x {ny}: more points than a number holds")))?;
    asperity::memory::check((points as u64).saturating_mul(64), || {
        format!("generating a surface of {nx} x {ny} points")
    })?;
    let dx = args.pixel_size;
    if !(dx.is_finite() && dx > 0.0) {
        return Err(usage(format!("--pixel-size must be positive, got {dx} m")));
    }
    if !(args.hurst > 0.0 && args.hurst < 1.0) {
        return Err(usage(format!("--hurst must lie in (0, 1), got {}", args.hurst)));
    }
    let positive = |name: &str, v: Option<f64>| -> Result<f64> {
        match v {
            Some(x) if x.is_finite() && x > 0.0 => Ok(x),
            Some(x) => Err(usage(format!("--{name} must be positive, got {x}"))),
            None => Err(usage(format!("--shape {} needs --{name}", args.shape))),
        }
    };
    let shape: Option<Box<dyn Profile>> = match args.shape.as_str() {
        "self-affine" => None,
        "sphere" => Some(Box::new(Sphere { radius: positive("radius", args.radius)? })),
        "cone" => Some(Box::new(RoundedCone {
            slope: positive("slope", args.slope)?,
            tip_radius: positive("radius", args.radius)?,
        })),
        "punch" => Some(Box::new(RoundedPunch {
            flat_radius: positive("flat-radius", args.flat_radius)?,
            edge_radius: positive("radius", args.radius)?,
        })),
        s => return Err(usage(format!("unknown --shape '{s}' (self-affine, sphere, cone or punch)"))),
    };
    if let Some(profile) = shape {
        let (cx, cy) = ((nx as f64 - 1.0) / 2.0, (ny as f64 - 1.0) / 2.0);
        let z = ndarray::Array2::from_shape_fn((ny, nx), |(i, j)| {
            -profile.height(((j as f64 - cx) * dx).hypot((i as f64 - cy) * dx))
        });
        return write_surface(&args, Surface::new(z, dx, dx)?, format!("{} centred on the grid", args.shape));
    }
    let width = nx.max(ny) as f64 * dx;
    let rolloff = args.rolloff.unwrap_or(width / 2.0);
    let cutoff = args.cutoff.unwrap_or(4.0 * dx);
    if !(rolloff > 0.0 && cutoff > 0.0 && cutoff <= rolloff) {
        // Blame what was given: the flags, or the grid their defaults follow.
        let given = |flag: &str, v: Option<f64>, default: &str| match v {
            Some(_) => flag.to_string(),
            None => format!("{flag} (default {default})"),
        };
        let (c, r) = (given("--cutoff", args.cutoff, "4 pixels"), given("--rolloff", args.rolloff, "half the width"));
        let hint = if args.cutoff.is_none() && args.rolloff.is_none() {
            format!("; --grid {nx}x{ny} is too small for a rough surface: give at least 8 points a side")
        } else {
            String::new()
        };
        return Err(usage(format!(
            "need 0 < {c} <= {r}, got {} and {}{hint}",
            format_length(cutoff),
            format_length(rolloff)
        )));
    }
    let params = SelfAffine {
        nx,
        ny,
        hurst: args.hurst,
        rolloff_waves: width / rolloff,
        cutoff_waves: width / cutoff,
        seed: args.seed,
    };
    let unit = self_affine(&params);
    let heights = match (args.rms_height, args.rms_slope) {
        (Some(h), _) if h.is_finite() && h > 0.0 => unit * h,
        (Some(h), _) => return Err(usage(format!("--rms-height must be positive, got {h} m"))),
        (None, Some(s)) if s.is_finite() && s > 0.0 => with_rms_slope(unit, dx, dx, s),
        (None, Some(s)) => return Err(usage(format!("--rms-slope must be positive, got {s}"))),
        (None, None) => with_rms_slope(unit, dx, dx, 0.1),
    };
    let what = format!("self-affine, H {}, seed {}", args.hurst, args.seed);
    write_surface(&args, Surface::new(heights, dx, dx)?, what)
}

fn write_surface(args: &GenerateArgs, surface: Surface, what: String) -> Result<Outcome> {
    let g = surface.grid();
    let (nx, ny, dx) = (g.nx, g.ny, g.dx);
    let ext = args.out.extension().map(|e| e.to_string_lossy().to_ascii_lowercase()).unwrap_or_default();
    let mut bytes = Vec::new();
    match ext.as_str() {
        "tif" | "tiff" => write_float_tiff(std::io::Cursor::new(&mut bytes), surface.heights(), Some((dx, dx)))
            .map_err(|e| anyhow::anyhow!("TIFF: {e}"))?,
        "gsf" => write_gsf(&mut bytes, surface.heights(), dx, dx)?,
        "nc" => write_netcdf(&mut bytes, surface.heights(), dx, dx)?,
        "txt" | "asc" => {
            let (lx, ly) = surface.size();
            writeln!(bytes, "# asperity generate: {what}")?;
            writeln!(bytes, "# Width: {lx:e} m\n# Height: {ly:e} m\n# Value units: m")?;
            for row in surface.heights().rows() {
                let line: Vec<String> = row.iter().map(|v| format!("{v:e}")).collect();
                writeln!(bytes, "{}", line.join(" "))?;
            }
        }
        _ => {
            return Err(usage(format!("{}: give a .tif, .tiff, .gsf, .nc or .txt file name (-o)", args.out.display())));
        }
    }
    // The error names the file.
    write_atomically(&args.out, &bytes)?;
    let stats = surface.stats();
    println!(
        "{}: {nx} x {ny} points, pixel {}, Sq {}, rms slope {:.4} (periodic), {what}",
        args.out.display(),
        format_length(dx),
        format_length(stats.moments.sq),
        asperity::surface::synthetic::rms_slope_periodic(surface.heights(), dx, dx),
    );
    Ok(Outcome::Success)
}
