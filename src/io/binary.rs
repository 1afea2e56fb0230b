//! Reading binary layouts safely: a cursor over the bytes of a file whose
//! every read is bounds-checked, and sample arrays decoded only after the
//! file is known to hold them.
//!
//! Every instrument format reader goes through [`Cursor`], so a truncated
//! file or a header that points past the end gives a [`ReadProblem`] naming
//! the offset, never a panic, and no array is allocated that the file's own
//! bytes could not fill.

use super::{Format, ReadProblem};

/// Byte order of a binary field.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Endian {
    /// Least significant byte first (x86, most instrument files).
    Little,
    /// Most significant byte first (Motorola, older Macintosh files).
    Big,
}

/// How one stored sample is laid out.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Sample {
    U8,
    I8,
    U16,
    I16,
    U32,
    I32,
    I64,
    U64,
    F32,
    F64,
}

impl Sample {
    /// Bytes per sample.
    pub(super) fn size(self) -> usize {
        match self {
            Sample::U8 | Sample::I8 => 1,
            Sample::U16 | Sample::I16 => 2,
            Sample::U32 | Sample::I32 | Sample::F32 => 4,
            Sample::I64 | Sample::U64 | Sample::F64 => 8,
        }
    }

    /// True for integer samples (whose unit can never be assumed).
    pub(super) fn is_integer(self) -> bool {
        !matches!(self, Sample::F32 | Sample::F64)
    }

    /// Decodes one sample from exactly `self.size()` bytes.
    fn decode(self, b: &[u8], endian: Endian) -> f64 {
        macro_rules! num {
            ($t:ty, $n:expr) => {{
                let a: [u8; $n] = b.try_into().expect("sample width");
                match endian {
                    Endian::Little => <$t>::from_le_bytes(a),
                    Endian::Big => <$t>::from_be_bytes(a),
                }
            }};
        }
        match self {
            Sample::U8 => f64::from(b[0]),
            Sample::I8 => f64::from(b[0] as i8),
            Sample::U16 => f64::from(num!(u16, 2)),
            Sample::I16 => f64::from(num!(i16, 2)),
            Sample::U32 => f64::from(num!(u32, 4)),
            Sample::I32 => f64::from(num!(i32, 4)),
            Sample::I64 => num!(i64, 8) as f64,
            Sample::U64 => num!(u64, 8) as f64,
            Sample::F32 => f64::from(num!(f32, 4)),
            Sample::F64 => num!(f64, 8),
        }
    }
}

/// Decodes `bytes` as consecutive samples. Non-finite floats become NaN
/// (an undefined point); `bytes.len()` must be a multiple of the sample size.
pub(super) fn decode_samples(bytes: &[u8], sample: Sample, endian: Endian) -> Vec<f64> {
    bytes
        .chunks_exact(sample.size())
        .map(|c| sample.decode(c, endian))
        .map(|v| if v.is_finite() { v } else { f64::NAN })
        .collect()
}

/// A read position in the bytes of one file; every read is checked against
/// the end, and errors name the format and the offset.
#[derive(Clone, Copy, Debug)]
pub(super) struct Cursor<'a> {
    data: &'a [u8],
    pos: usize,
    format: Format,
}

impl<'a> Cursor<'a> {
    /// A cursor at the start of `data`, a file of `format`.
    pub(super) fn new(data: &'a [u8], format: Format) -> Self {
        Cursor { data, pos: 0, format }
    }

    /// A problem in this file, worded for the user.
    pub(super) fn problem(&self, message: impl Into<String>) -> ReadProblem {
        ReadProblem::Malformed { format: self.format, message: message.into() }
    }

    /// The offset of the next read.
    pub(super) fn pos(&self) -> usize {
        self.pos
    }

    /// The length of the whole file.
    pub(super) fn len(&self) -> usize {
        self.data.len()
    }

    /// Bytes left after the read position.
    pub(super) fn remaining(&self) -> usize {
        self.data.len() - self.pos
    }

    /// Moves the read position to `offset` from the start.
    pub(super) fn seek(&mut self, offset: usize) -> Result<(), ReadProblem> {
        if offset > self.data.len() {
            return Err(self.problem(format!(
                "an offset points to byte {offset}, past the end of the file ({} bytes): truncated?",
                self.data.len()
            )));
        }
        self.pos = offset;
        Ok(())
    }

    /// A cursor at `offset`, leaving this one where it is.
    pub(super) fn at(&self, offset: usize) -> Result<Cursor<'a>, ReadProblem> {
        let mut c = *self;
        c.seek(offset)?;
        Ok(c)
    }

    /// The next `n` bytes.
    pub(super) fn take(&mut self, n: usize) -> Result<&'a [u8], ReadProblem> {
        if n > self.remaining() {
            return Err(self.problem(format!(
                "the file ends at byte {}, but {n} bytes are needed from byte {}: truncated?",
                self.data.len(),
                self.pos
            )));
        }
        let out = &self.data[self.pos..self.pos + n];
        self.pos += n;
        Ok(out)
    }

    /// Skips `n` bytes.
    pub(super) fn skip(&mut self, n: usize) -> Result<(), ReadProblem> {
        self.take(n).map(|_| ())
    }

    fn array<const N: usize>(&mut self) -> Result<[u8; N], ReadProblem> {
        Ok(self.take(N)?.try_into().expect("N bytes taken"))
    }

    pub(super) fn u8(&mut self) -> Result<u8, ReadProblem> {
        Ok(self.array::<1>()?[0])
    }
    pub(super) fn u16(&mut self, e: Endian) -> Result<u16, ReadProblem> {
        let a = self.array()?;
        Ok(if e == Endian::Little { u16::from_le_bytes(a) } else { u16::from_be_bytes(a) })
    }
    pub(super) fn i16(&mut self, e: Endian) -> Result<i16, ReadProblem> {
        let a = self.array()?;
        Ok(if e == Endian::Little { i16::from_le_bytes(a) } else { i16::from_be_bytes(a) })
    }
    pub(super) fn u32(&mut self, e: Endian) -> Result<u32, ReadProblem> {
        let a = self.array()?;
        Ok(if e == Endian::Little { u32::from_le_bytes(a) } else { u32::from_be_bytes(a) })
    }
    pub(super) fn i32(&mut self, e: Endian) -> Result<i32, ReadProblem> {
        let a = self.array()?;
        Ok(if e == Endian::Little { i32::from_le_bytes(a) } else { i32::from_be_bytes(a) })
    }
    pub(super) fn u64(&mut self, e: Endian) -> Result<u64, ReadProblem> {
        let a = self.array()?;
        Ok(if e == Endian::Little { u64::from_le_bytes(a) } else { u64::from_be_bytes(a) })
    }
    pub(super) fn i64(&mut self, e: Endian) -> Result<i64, ReadProblem> {
        let a = self.array()?;
        Ok(if e == Endian::Little { i64::from_le_bytes(a) } else { i64::from_be_bytes(a) })
    }
    pub(super) fn f32(&mut self, e: Endian) -> Result<f32, ReadProblem> {
        let a = self.array()?;
        Ok(if e == Endian::Little { f32::from_le_bytes(a) } else { f32::from_be_bytes(a) })
    }
    pub(super) fn f64(&mut self, e: Endian) -> Result<f64, ReadProblem> {
        let a = self.array()?;
        Ok(if e == Endian::Little { f64::from_le_bytes(a) } else { f64::from_be_bytes(a) })
    }

    /// A fixed-width text field of `n` bytes: cut at the first NUL, trailing
    /// spaces removed, bytes outside UTF-8 read as Latin-1 (instrument files
    /// write `µ` as the single byte 0xB5).
    pub(super) fn text(&mut self, n: usize) -> Result<String, ReadProblem> {
        let raw = self.take(n)?;
        let raw = raw.iter().position(|&b| b == 0).map_or(raw, |end| &raw[..end]);
        Ok(latin1_or_utf8(raw).trim_end().to_string())
    }

    /// `count` samples of `sample` in `endian` order, read only once the
    /// file is known to hold them all; `what` names them in the error.
    pub(super) fn samples(
        &mut self,
        count: usize,
        sample: Sample,
        endian: Endian,
        what: &str,
    ) -> Result<Vec<f64>, ReadProblem> {
        let need = count.checked_mul(sample.size()).filter(|&n| n <= self.remaining()).ok_or_else(|| {
            self.problem(format!(
                "{what}: {count} samples of {} bytes from byte {} need more than the {} bytes left: truncated or a damaged header?",
                sample.size(),
                self.pos,
                self.remaining()
            ))
        })?;
        Ok(decode_samples(self.take(need)?, sample, endian))
    }
}

/// Text as UTF-8 where it is, else as Latin-1 (one char per byte).
pub(super) fn latin1_or_utf8(raw: &[u8]) -> String {
    match std::str::from_utf8(raw) {
        Ok(s) => s.to_string(),
        Err(_) => raw.iter().map(|&b| char::from(b)).collect(),
    }
}

/// A grid size read from a header: both counts positive and their product
/// at most `max_points`; `what` names the header fields in the error.
pub(super) fn grid_size(
    format: Format,
    nx: i64,
    ny: i64,
    max_points: usize,
    what: &str,
) -> Result<(usize, usize), ReadProblem> {
    let bad = || ReadProblem::Malformed {
        format,
        message: format!("{what}: a grid of {nx} x {ny} points (a damaged header?)"),
    };
    let nx = usize::try_from(nx).ok().filter(|&n| n > 0).ok_or_else(bad)?;
    let ny = usize::try_from(ny).ok().filter(|&n| n > 0).ok_or_else(bad)?;
    nx.checked_mul(ny).filter(|&n| n <= max_points).ok_or_else(bad)?;
    Ok((nx, ny))
}

/// The largest grid a reader accepts (16384^2 points): larger headers are
/// damaged or hostile, and refused before anything is allocated.
pub(super) const MAX_POINTS: usize = 1 << 28;

/// Stored values that mark an undefined point.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Invalid {
    /// Only non-finite floats (always undefined).
    NonFinite,
    /// This stored value (before any scale), e.g. the smallest int32.
    Equal(f64),
    /// Stored values at or above this (e.g. Wyko's 1e38).
    AtLeast(f64),
}

/// Where and how the samples of one channel are stored in its file, so that
/// they are decoded only for the channel used, straight into the map (the
/// file need not be held in memory meanwhile). Made by
/// [`Cursor::raw_samples`], which checks that the file holds them.
///
/// A stored sample `s` gives the value `s * scale + shift`, or NaN where
/// `invalid` says so. Samples are stored row after row (x fastest), or
/// column after column with `column_major`; with `bottom_up` the first
/// stored row is the last row of the map.
#[derive(Clone, Debug, PartialEq)]
pub struct RawSamples {
    pub(super) offset: usize,
    pub(super) sample: Sample,
    pub(super) endian: Endian,
    pub(super) nx: usize,
    pub(super) ny: usize,
    pub(super) column_major: bool,
    pub(super) bottom_up: bool,
    pub(super) scale: f64,
    pub(super) shift: f64,
    pub(super) invalid: Invalid,
}

impl RawSamples {
    /// Bytes the samples take in the file.
    pub(super) fn byte_len(&self) -> usize {
        // Bounded where the samples are found (`Cursor::raw_samples`);
        // saturating all the same, so that no product wraps round.
        self.nx.saturating_mul(self.ny).saturating_mul(self.sample.size())
    }

    /// Values are `stored * scale + shift`.
    pub(super) fn scaled(mut self, scale: f64, shift: f64) -> Self {
        self.scale = scale;
        self.shift = shift;
        self
    }

    /// Stored values that mark undefined points.
    pub(super) fn invalid(mut self, invalid: Invalid) -> Self {
        self.invalid = invalid;
        self
    }

    /// Samples stored column after column (y fastest).
    pub(super) fn column_major(mut self) -> Self {
        self.column_major = true;
        self
    }

    /// The first stored row is the last (bottom) row of the map.
    pub(super) fn bottom_up(mut self) -> Self {
        self.bottom_up = true;
        self
    }

    /// Refuses to decode a map larger than the memory this process may take.
    fn check_memory(&self) -> Result<(), ReadProblem> {
        let (nx, ny) = (self.nx, self.ny);
        crate::memory::check((nx.saturating_mul(ny) as u64).saturating_mul(8), || {
            format!("decoding a map of {nx} x {ny} points")
        })?;
        Ok(())
    }

    /// Decodes the samples out of the whole file held in memory.
    pub(super) fn decode(&self, file: &[u8]) -> Result<ndarray::Array2<f64>, ReadProblem> {
        let end = self.offset.checked_add(self.byte_len()).filter(|&e| e <= file.len()).ok_or_else(|| {
            ReadProblem::Io(std::io::Error::new(
                std::io::ErrorKind::UnexpectedEof,
                format!(
                    "the file ends before its samples (bytes {} to {})",
                    self.offset,
                    self.offset.saturating_add(self.byte_len())
                ),
            ))
        })?;
        self.check_memory()?;
        let mut out = vec![0.0; self.nx * self.ny];
        self.decode_run(&file[self.offset..end], 0, &mut out);
        Ok(self.arrange(out))
    }

    /// Decodes the samples reading them from `file` in runs, so that only the
    /// map is held in memory, not the file.
    pub(super) fn decode_from(
        &self,
        file: &mut (impl std::io::Read + std::io::Seek),
    ) -> Result<ndarray::Array2<f64>, ReadProblem> {
        // Runs of whole samples, about 4 MB each.
        self.decode_in_runs(file, ((4 << 20) / self.sample.size()).max(1))
    }

    /// [`Self::decode_from`] in runs of `run` samples.
    fn decode_in_runs(
        &self,
        file: &mut (impl std::io::Read + std::io::Seek),
        run: usize,
    ) -> Result<ndarray::Array2<f64>, ReadProblem> {
        use std::io::SeekFrom;
        file.seek(SeekFrom::Start(self.offset as u64))?;
        let size = self.sample.size();
        let total = self.nx * self.ny;
        self.check_memory()?;
        let mut out = vec![0.0; total];
        let mut buffer = vec![0u8; run.min(total) * size];
        let mut done = 0;
        while done < total {
            let count = run.min(total - done);
            let bytes = &mut buffer[..count * size];
            file.read_exact(bytes).map_err(|e| {
                ReadProblem::Io(std::io::Error::new(
                    e.kind(),
                    format!(
                        "reading samples at byte {}: {e} (was the file changed while it was read?)",
                        self.offset + done * size
                    ),
                ))
            })?;
            self.decode_run(bytes, done, &mut out);
            done += count;
        }
        Ok(self.arrange(out))
    }

    /// Decodes the stored samples `first..` held in `bytes` straight into
    /// their places in the map `out` (rows = y from the top, x fastest).
    fn decode_run(&self, bytes: &[u8], first: usize, out: &mut [f64]) {
        let (scale, shift, invalid) = (self.scale, self.shift, self.invalid);
        let finish = move |v: f64| -> f64 {
            let bad = match invalid {
                Invalid::NonFinite => false,
                Invalid::Equal(x) => v == x,
                Invalid::AtLeast(x) => v >= x,
            };
            if bad || !v.is_finite() { f64::NAN } else { v * scale + shift }
        };
        macro_rules! run {
            ($t:ty, $n:expr) => {{
                let conv: fn([u8; $n]) -> $t =
                    if self.endian == Endian::Little { <$t>::from_le_bytes } else { <$t>::from_be_bytes };
                self.place(bytes, first, out, $n, |c| finish(conv(c.try_into().expect("sample width")) as f64))
            }};
        }
        match self.sample {
            Sample::U8 => self.place(bytes, first, out, 1, |c| finish(f64::from(c[0]))),
            Sample::I8 => self.place(bytes, first, out, 1, |c| finish(f64::from(c[0] as i8))),
            Sample::U16 => run!(u16, 2),
            Sample::I16 => run!(i16, 2),
            Sample::U32 => run!(u32, 4),
            Sample::I32 => run!(i32, 4),
            Sample::U64 => run!(u64, 8),
            Sample::I64 => run!(i64, 8),
            Sample::F32 => run!(f32, 4),
            Sample::F64 => run!(f64, 8),
        }
    }

    /// Puts the value of each stored sample (`size` bytes) where it belongs:
    /// stored rows go to their row (from the bottom with `bottom_up`) in
    /// contiguous runs; stored columns go down their column.
    fn place(&self, bytes: &[u8], first: usize, out: &mut [f64], size: usize, value: impl Fn(&[u8]) -> f64) {
        let (nx, ny) = (self.nx, self.ny);
        let row_of = |r: usize| if self.bottom_up { ny - 1 - r } else { r };
        let mut samples = bytes.chunks_exact(size);
        let end = first + bytes.len() / size;
        let mut k = first;
        if self.column_major {
            for c in samples {
                out[row_of(k % ny) * nx + k / ny] = value(c);
                k += 1;
            }
            return;
        }
        while k < end {
            let (row, col) = (k / nx, k % nx);
            let len = (nx - col).min(end - k);
            let at = row_of(row) * nx + col;
            for (d, c) in out[at..at + len].iter_mut().zip(samples.by_ref()) {
                *d = value(c);
            }
            k += len;
        }
    }

    /// The decoded samples, already in place, as a map.
    fn arrange(&self, values: Vec<f64>) -> ndarray::Array2<f64> {
        ndarray::Array2::from_shape_vec((self.ny, self.nx), values).expect("nx * ny samples")
    }
}

impl Cursor<'_> {
    /// The `nx x ny` samples at the read position, checked to lie inside the
    /// file and not decoded yet; the cursor moves past them. `what` names
    /// them in the error.
    pub(super) fn raw_samples(
        &mut self,
        nx: usize,
        ny: usize,
        sample: Sample,
        endian: Endian,
        what: &str,
    ) -> Result<RawSamples, ReadProblem> {
        let count = nx
            .checked_mul(ny)
            .filter(|&n| n > 0 && n <= MAX_POINTS)
            .ok_or_else(|| self.problem(format!("{what}: a grid of {nx} x {ny} points (a damaged header?)")))?;
        let offset = self.pos;
        let need = count * sample.size();
        if need > self.remaining() {
            return Err(self.problem(format!(
                "{what}: {nx} x {ny} samples of {} bytes from byte {offset} need {need} bytes, the file has {} left: truncated or a damaged header?",
                sample.size(),
                self.remaining()
            )));
        }
        self.pos += need;
        Ok(RawSamples {
            offset,
            sample,
            endian,
            nx,
            ny,
            column_major: false,
            bottom_up: false,
            scale: 1.0,
            shift: 0.0,
            invalid: Invalid::NonFinite,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_read_is_checked_against_the_end() {
        let bytes = [1u8, 0, 0, 0, 0x40, 0x49, 0x0f, 0xdb];
        let mut c = Cursor::new(&bytes, Format::Tiff);
        assert_eq!(c.u32(Endian::Little).unwrap(), 1);
        assert!((c.f32(Endian::Big).unwrap() - std::f32::consts::PI).abs() < 1e-6);
        let e = c.u8().unwrap_err().to_string();
        assert!(e.contains("ends at byte 8") && e.contains("truncated"), "{e}");
        assert!(c.at(9).is_err());
        assert!(c.at(8).is_ok());
    }

    #[test]
    fn samples_are_refused_before_allocating_when_the_file_is_too_short() {
        let bytes = [0u8; 16];
        let mut c = Cursor::new(&bytes, Format::Tiff);
        let e = c.samples(usize::MAX / 2, Sample::F64, Endian::Little, "heights").unwrap_err().to_string();
        assert!(e.contains("heights") && e.contains("damaged header"), "{e}");
        let v = c.samples(4, Sample::I16, Endian::Big, "heights").unwrap();
        assert_eq!(v, vec![0.0; 4]);
    }

    #[test]
    fn samples_of_every_type_decode_in_both_byte_orders() {
        assert_eq!(decode_samples(&[0xff, 0xfe], Sample::I16, Endian::Little), vec![-257.0]);
        assert_eq!(decode_samples(&[0xff, 0xfe], Sample::I16, Endian::Big), vec![-2.0]);
        assert_eq!(decode_samples(&[0xff], Sample::I8, Endian::Big), vec![-1.0]);
        assert_eq!(decode_samples(&1.5f64.to_be_bytes(), Sample::F64, Endian::Big), vec![1.5]);
        assert!(decode_samples(&f32::INFINITY.to_le_bytes(), Sample::F32, Endian::Little)[0].is_nan());
        assert_eq!(decode_samples(&(-7i64).to_le_bytes(), Sample::I64, Endian::Little), vec![-7.0]);
    }

    #[test]
    fn text_fields_stop_at_nul_and_read_latin1() {
        let mut c = Cursor::new(b"ab\xb5m  \0xyz", Format::Tiff);
        assert_eq!(c.text(9).unwrap(), "ab\u{b5}m");
        assert_eq!(c.pos(), 9);
    }

    #[test]
    fn grid_sizes_must_be_positive_and_bounded() {
        assert_eq!(grid_size(Format::Tiff, 3, 4, 100, "w, h").unwrap(), (3, 4));
        assert!(grid_size(Format::Tiff, -3, 4, 100, "w, h").is_err());
        assert!(grid_size(Format::Tiff, 0, 4, 100, "w, h").is_err());
        let e = grid_size(Format::Tiff, 1 << 20, 1 << 20, 1 << 30, "w, h").unwrap_err().to_string();
        assert!(e.contains("1048576 x 1048576"), "{e}");
    }

    #[test]
    fn raw_samples_decode_the_same_from_memory_and_from_a_file_in_every_order() {
        // 3 x 2 int16 big-endian after a 5-byte header: 1 2 3 / 4 -32768 6.
        let mut bytes = b"head:".to_vec();
        for v in [1i16, 2, 3, 4, i16::MIN, 6] {
            bytes.extend_from_slice(&v.to_be_bytes());
        }
        let mut c = Cursor::new(&bytes, Format::Tiff);
        c.skip(5).unwrap();
        let raw = c.raw_samples(3, 2, Sample::I16, Endian::Big, "heights").unwrap();
        assert_eq!(c.remaining(), 0);
        let raw = raw.scaled(2.0, 1.0).invalid(Invalid::Equal(f64::from(i16::MIN)));
        let m = raw.decode(&bytes).unwrap();
        assert_eq!(m[[0, 0]], 3.0);
        assert_eq!(m[[0, 2]], 7.0);
        assert!(m[[1, 1]].is_nan());
        let from_file = raw.decode_from(&mut std::io::Cursor::new(&bytes)).unwrap();
        assert!(m.iter().zip(from_file.iter()).all(|(a, b)| a == b || (a.is_nan() && b.is_nan())));
        // Bottom-up rows.
        let up = raw.clone().bottom_up().decode(&bytes).unwrap();
        assert_eq!(up[[0, 0]], 9.0);
        assert_eq!(up[[1, 2]], 7.0);
        // Column-major: stored 1 2 | 3 4 | min 6 are columns of a 3 x 2 map.
        let cm = raw.column_major().decode(&bytes).unwrap();
        assert_eq!(cm.dim(), (2, 3));
        assert_eq!((cm[[0, 0]], cm[[1, 0]], cm[[0, 1]]), (3.0, 5.0, 7.0));
        assert!(cm[[0, 2]].is_nan());
    }

    #[test]
    fn raw_samples_past_the_end_are_refused_when_found() {
        let bytes = [0u8; 10];
        let mut c = Cursor::new(&bytes, Format::Tiff);
        let e = c.raw_samples(3, 2, Sample::I16, Endian::Little, "heights").unwrap_err().to_string();
        assert!(e.contains("need 12 bytes") && e.contains("10 left"), "{e}");
        assert!(c.raw_samples(1 << 20, 1 << 20, Sample::U8, Endian::Little, "heights").is_err());
        // A file that shrank after it was scanned fails cleanly.
        let mut c = Cursor::new(&bytes, Format::Tiff);
        let raw = c.raw_samples(5, 1, Sample::I16, Endian::Little, "heights").unwrap();
        assert!(raw.decode(&bytes[..6]).is_err());
        assert!(raw.decode_from(&mut std::io::Cursor::new(&bytes[..6])).is_err());
    }

    #[test]
    fn runs_that_split_rows_and_columns_decode_like_one_run() {
        // 5 x 3 float32 little-endian.
        let bytes: Vec<u8> = (0..15).flat_map(|k| (k as f32).to_le_bytes()).collect();
        let mut c = Cursor::new(&bytes, Format::Tiff);
        let raw = c.raw_samples(5, 3, Sample::F32, Endian::Little, "heights").unwrap();
        for layout in [raw.clone(), raw.clone().bottom_up(), raw.clone().column_major(), raw.column_major().bottom_up()]
        {
            let whole = layout.decode(&bytes).unwrap();
            for run in 1..16 {
                let parts = layout.decode_in_runs(&mut std::io::Cursor::new(&bytes), run).unwrap();
                assert_eq!(parts, whole, "run of {run}");
            }
        }
    }
}
