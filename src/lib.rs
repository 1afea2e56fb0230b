//! asperity: contact of rough surfaces, from measured scans to contact area.
//!
//! The library holds the science; the `asperity` binary is a thin CLI on top.
//! Data flows one way: [`io`] reads a file into a [`surface::Surface`] (SI
//! units), [`solver`] solves the elastic-perfectly plastic contact on it with
//! the FFT operator of [`elastic`], and the CLI reports the result.

pub mod batch;
pub mod contact;
pub mod elastic;
pub mod export;
pub mod files;
pub mod io;
pub mod material;
pub mod memory;
pub mod prepare;
pub mod reference;
pub mod solver;
pub mod surface;
pub mod units;
