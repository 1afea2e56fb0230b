//! TIFF height maps: single-channel 32/64-bit float images, first page.

use std::io::Cursor;

use ndarray::Array2;
use tiff::decoder::{Decoder, DecodingResult};
use tiff::encoder::{TiffEncoder, colortype};

use super::ReadProblem;

/// Decodes the first page of a TIFF file held in memory as heights (m).
pub(super) fn read_tiff(bytes: &[u8]) -> Result<Array2<f64>, ReadProblem> {
    let tiff_err = |e: tiff::TiffError| ReadProblem::Tiff(e.to_string());
    let mut decoder = Decoder::new(Cursor::new(bytes)).map_err(tiff_err)?;
    let (width, height) = decoder.dimensions().map_err(tiff_err)?;
    let colour = decoder.colortype().map_err(tiff_err)?;
    if !matches!(colour, tiff::ColorType::Gray(_)) {
        return Err(ReadProblem::Unsupported(format!(
            "TIFF with colour type {colour:?}; a height map has one channel"
        )));
    }
    let (nx, ny) = (width as usize, height as usize);
    let data: Vec<f64> = match decoder.read_image().map_err(tiff_err)? {
        DecodingResult::F32(v) => v.into_iter().map(f64::from).collect(),
        DecodingResult::F64(v) => v,
        other => {
            return Err(ReadProblem::Unsupported(format!(
                "TIFF with {} samples: integer heights need a height scale, which asperity does not take yet; \
                 convert to 32-bit float in metres",
                sample_name(&other)
            )));
        }
    };
    if data.len() != nx * ny {
        return Err(ReadProblem::Tiff(format!(
            "expected {} samples for {nx} x {ny}, decoded {}",
            nx * ny,
            data.len()
        )));
    }
    if let Some(index) = data.iter().position(|v| !v.is_finite()) {
        return Err(ReadProblem::Tiff(format!(
            "height at row {}, column {} is not finite ({}); holes are not supported yet",
            index / nx,
            index % nx,
            data[index]
        )));
    }
    Ok(Array2::from_shape_vec((ny, nx), data).expect("length checked"))
}

fn sample_name(result: &DecodingResult) -> &'static str {
    match result {
        DecodingResult::U8(_) => "8-bit unsigned",
        DecodingResult::U16(_) => "16-bit unsigned",
        DecodingResult::U32(_) => "32-bit unsigned",
        DecodingResult::U64(_) => "64-bit unsigned",
        DecodingResult::I8(_) => "8-bit signed",
        DecodingResult::I16(_) => "16-bit signed",
        DecodingResult::I32(_) => "32-bit signed",
        DecodingResult::I64(_) => "64-bit signed",
        DecodingResult::F16(_) => "16-bit float",
        DecodingResult::F32(_) => "32-bit float",
        DecodingResult::F64(_) => "64-bit float",
    }
}

/// Writes `values` as a single-page 32-bit float grey TIFF (rows = y).
pub fn write_float_tiff<W: std::io::Write + std::io::Seek>(
    out: W,
    values: &Array2<f64>,
) -> Result<(), tiff::TiffError> {
    let (ny, nx) = values.dim();
    let data: Vec<f32> = values.iter().map(|&v| v as f32).collect();
    let mut encoder = TiffEncoder::new(out)?;
    encoder.write_image::<colortype::Gray32Float>(nx as u32, ny as u32, &data)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn float_tiff_round_trips_through_writer_and_reader() {
        let values = Array2::from_shape_fn((3, 5), |(i, j)| (i as f64 - 2.0 * j as f64) * 0.25e-6);
        let mut buf = Cursor::new(Vec::new());
        write_float_tiff(&mut buf, &values).unwrap();
        let back = read_tiff(buf.get_ref()).unwrap();
        assert_eq!(back.dim(), (3, 5));
        for (a, b) in back.iter().zip(values.iter()) {
            assert_eq!(*a, *b as f32 as f64);
        }
    }

    #[test]
    fn integer_tiff_is_refused_with_reason() {
        let mut buf = Cursor::new(Vec::new());
        TiffEncoder::new(&mut buf)
            .unwrap()
            .write_image::<colortype::Gray16>(2, 2, &[1, 2, 3, 4])
            .unwrap();
        let e = read_tiff(buf.get_ref()).unwrap_err().to_string();
        assert!(e.contains("16-bit unsigned") && e.contains("height scale"), "{e}");
    }

    #[test]
    fn truncated_tiff_is_an_error_not_a_panic() {
        let mut buf = Cursor::new(Vec::new());
        write_float_tiff(&mut buf, &Array2::zeros((8, 8))).unwrap();
        let bytes = buf.into_inner();
        for cut in [4, 8, 20, bytes.len() / 2, bytes.len() - 3] {
            assert!(read_tiff(&bytes[..cut]).is_err(), "cut at {cut}");
        }
    }
}
