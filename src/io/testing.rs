//! What the readers' tests share: randomly damaged copies of a file, and
//! every channel of what a reader makes of one (an error is fine, a panic
//! is not).

use super::{ReadProblem, SampleSource, Scan};

/// The bytes that damage a text header most: digits, signs and the
/// separators of `key = value` and `key: value` lines.
pub(super) const HEADER_TEXT: &[u8] = b"0123456789-.e =:\n";

/// How the copies of a file are damaged.
#[derive(Clone, Copy, Debug)]
pub(super) struct Damage {
    /// The bytes written at a damaged place half of the time (any byte the
    /// other half); empty for any byte always.
    pub palette: &'static [u8],
    /// Every this many copies (from the first) the copy is also cut short;
    /// 0 for never.
    pub cut_every: usize,
}

impl Damage {
    /// One to four bytes replaced by any byte.
    pub const ANY_BYTE: Damage = Damage { palette: &[], cut_every: 0 };
    /// One to four bytes replaced, half of the time by a byte of
    /// [`HEADER_TEXT`]; every seventh copy cut short as well.
    pub const TEXT_HEADER: Damage = Damage { palette: HEADER_TEXT, cut_every: 7 };

    /// Calls `check` on `count` copies of `bytes` damaged this way, the same
    /// damage on every run (so that a failure repeats).
    pub fn copies(self, bytes: &[u8], count: usize, mut check: impl FnMut(&[u8])) {
        assert!(!bytes.is_empty(), "a file to damage");
        // xorshift64.
        let mut state = 0x2545_f491_4f6c_dd1du64;
        let mut next = move || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            state
        };
        let palette = self.palette;
        for round in 0..count {
            let mut copy = bytes.to_vec();
            for _ in 0..1 + next() % 4 {
                let at = (next() % copy.len() as u64) as usize;
                let r = next();
                copy[at] = if palette.is_empty() || r % 2 == 1 {
                    (r >> 8) as u8
                } else {
                    palette[(r / 2 % palette.len() as u64) as usize]
                };
            }
            if self.cut_every > 0 && round % self.cut_every == 0 {
                copy.truncate((next() % copy.len() as u64) as usize);
            }
            check(&copy);
        }
    }
}

/// Calls `check` on `count` copies of `bytes`, each with one to four bytes
/// replaced at random (the same on every run).
pub(super) fn damaged_copies(bytes: &[u8], count: usize, check: impl FnMut(&[u8])) {
    Damage::ANY_BYTE.copies(bytes, count, check);
}

/// Reads `bytes` with `read` and decodes every channel of the scan: errors
/// are fine, panics are not.
pub(super) fn read_every_channel(bytes: &[u8], read: impl Fn(&[u8]) -> Result<Scan, ReadProblem>) {
    if let Ok(scan) = read(bytes) {
        for i in 0..scan.channels.len() {
            let _ = scan.clone().into_channel(i, SampleSource::Bytes(bytes));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn copies_are_damaged_the_same_way_on_every_run() {
        let bytes = [b'a'; 64];
        let collect = |damage: Damage| {
            let mut copies = Vec::new();
            damage.copies(&bytes, 50, |c| copies.push(c.to_vec()));
            copies
        };
        let first = collect(Damage::TEXT_HEADER);
        assert_eq!(first, collect(Damage::TEXT_HEADER));
        assert_eq!(first.len(), 50);
        // Every seventh copy is cut short, from the first.
        assert!(first.iter().step_by(7).all(|c| c.len() < bytes.len()));
        assert!(first.iter().enumerate().filter(|(k, _)| k % 7 != 0).all(|(_, c)| c.len() == bytes.len()));
        // Some damage from the palette, and every copy damaged.
        assert!(first.iter().flatten().any(|b| HEADER_TEXT.contains(b)));
        let mut any = Vec::new();
        damaged_copies(&bytes, 50, |c| any.push(c.to_vec()));
        assert!(any.iter().all(|c| c.len() == bytes.len() && c != &bytes));
    }
}
