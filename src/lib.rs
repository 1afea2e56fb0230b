//! asperity: contact of rough surfaces, from measured scans to contact area.
//!
//! The library holds the science; the `asperity` command line (the default
//! feature `cli`) and the Python package are thin clients of it. Data flows
//! one way: [`io`] reads a file (every channel, with the scale the file
//! states) and [`prepare`] makes it a [`surface::Surface`] in SI units,
//! levelled; [`contact::Contact`] solves the elastic-perfectly plastic
//! contact on it with the FFT operator of [`elastic`] and the solver of
//! [`solver`]; [`export`] draws the maps; [`batch`] runs many surfaces and
//! loads from a manifest.
//!
//! The main path, from a file to a load-area curve and its maps:
//!
//! ```
//! use asperity::contact::Contact;
//! use asperity::export::{CaseLabel, load_folder, write_case_maps};
//! use asperity::io::{Overrides, ReadOptions};
//! use asperity::prepare::{LoadedAny, load_any};
//! use asperity::summary::CaseSummary;
//! use asperity::surface::Level;
//!
//! # fn main() -> Result<(), Box<dyn std::error::Error>> {
//! # let folder = tempfile::tempdir()?;
//! # let path = folder.path().join("scan.gsf");
//! # let heights = ndarray::Array2::from_shape_fn((64, 64), |(y, x)| {
//! #     2e-7 * (x as f64 * 0.3).sin() * (y as f64 * 0.2).cos() + 1e-9 * x as f64
//! # });
//! # asperity::io::write_gsf(std::fs::File::create(&path)?, &heights, 1e-6, 1e-6)?;
//! # let maps = folder.path().join("maps");
//! // Read the default channel of heights, plane-levelled; the file states
//! // its pixel size and height unit.
//! let LoadedAny::Map(map) = load_any(&path, &Overrides::default(), &ReadOptions::default(), Level::Plane)? else {
//!     panic!("a profile");
//! };
//! // E* = 100 GPa, p_max = 3 GPa, non-periodic (DC-FFT).
//! let mut contact = Contact::new(&map.surface).modulus(100e9).pmax(3e9).build()?;
//! for s in contact.curve(&[10e6, 100e6, 1e9])? {
//!     let case = CaseSummary::new(&s, map.surface.grid());
//!     println!("{} Pa: area {:.4}, plastic {:.4}", case.mean_pressure_pa, case.area_fraction, case.plastic_fraction);
//!     assert!(case.converged && case.area_fraction > 0.0);
//!     // pressure.png, contact.png, gap.png, pressure.tiff, gap.tiff in maps/<load>/, drawn at
//!     // their default size (None; Some(n): the longer side n pixels)
//!     let label = CaseLabel { surface: "scan".into(), mean_pressure: s.mean_pressure, load: case.load_n, pmax: Some(3e9), key: None };
//!     write_case_maps(&maps.join(load_folder(s.mean_pressure)), &s, map.surface.grid(), &label, None)?;
//! }
//! # assert!(maps.join("10MPa/pressure.png").is_file() && maps.join("1GPa/gap.tiff").is_file());
//! # Ok(())
//! # }
//! ```

#![deny(missing_docs)]

/// The version of asperity (`Cargo.toml`), written into every result it
/// reports: the solve JSON, the batch rows and curves, the summaries.
pub const VERSION: &str = env!("CARGO_PKG_VERSION");

pub mod batch;
pub mod contact;
pub mod csv;
pub mod elastic;
pub mod export;
pub mod files;
pub mod io;
pub mod material;
pub mod memory;
pub mod prepare;
pub mod printable;
pub mod record;
pub mod reference;
pub mod settings;
pub mod setup;
pub mod solver;
pub mod stress;
pub mod summary;
pub mod surface;
pub mod units;
