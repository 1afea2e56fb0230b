//! What a file holds: one or more channels (maps or profiles), each with the
//! scale the file states, and the choice of the channel a command uses.

use ndarray::Array2;

use super::binary::RawSamples;
use super::{Format, HeightMap, Quantity, ReadProblem};

/// The values of a channel: decoded, or where the file stores them.
#[derive(Clone, Debug, PartialEq)]
pub enum ChannelData {
    /// Values as stored (times any gain the format defines), shape
    /// `(ny, nx)` with rows = y; a profile has one row. NaN at undefined
    /// points.
    Values(Array2<f64>),
    /// Samples in the file, decoded only when the channel is used.
    Raw(RawSamples),
}

/// Where a scan's raw samples are read from when a channel is decoded.
#[derive(Clone, Copy, Debug)]
pub enum SampleSource<'a> {
    /// The whole file, in memory.
    Bytes(&'a [u8]),
    /// The file on disk, read again for the samples alone.
    File(&'a std::path::Path),
}

/// One data channel of a file: a map, or a profile (one row), with the
/// values as stored and the scale the file states for them.
#[derive(Clone, Debug, PartialEq)]
pub struct Channel {
    /// The channel's name as the file gives it (`Height`, `ZSensor`,
    /// `Phase`...), or a name the reader made up where the file has none.
    pub name: String,
    /// The values, decoded or not yet.
    pub data: ChannelData,
    /// SI units per stored value (metres for heights, pascals for
    /// pressures), when the file states the unit; `None` when it does not.
    pub value_scale: Option<f64>,
    /// Pixel size `(dx, dy)` in metres, when the file states it (for a
    /// profile, `dy` repeats `dx`).
    pub pixel_size: Option<(f64, f64)>,
    /// True for integer samples without a stated unit: they can never be
    /// taken as metres.
    pub integer: bool,
    /// What the values are.
    pub quantity: Quantity,
    /// The unit of the values as the file names it (`nm`, `V`, `deg`),
    /// where it names one.
    pub unit: Option<String>,
}

impl Channel {
    /// A channel of heights with the given values and nothing stated yet.
    pub fn heights(name: impl Into<String>, values: Array2<f64>) -> Self {
        Channel {
            name: name.into(),
            data: ChannelData::Values(values),
            value_scale: None,
            pixel_size: None,
            integer: false,
            quantity: Quantity::Length,
            unit: None,
        }
    }

    /// A channel of heights stored raw in the file, nothing stated yet.
    pub(super) fn raw(name: impl Into<String>, raw: RawSamples) -> Self {
        Channel { data: ChannelData::Raw(raw), ..Channel::heights(name, Array2::zeros((0, 0))) }
    }

    /// True for a line scan (one row of values).
    pub fn is_profile(&self) -> bool {
        self.points().1 == 1
    }

    /// Points `(nx, ny)`.
    pub fn points(&self) -> (usize, usize) {
        match &self.data {
            ChannelData::Values(v) => (v.ncols(), v.nrows()),
            ChannelData::Raw(r) => (r.nx, r.ny),
        }
    }

    /// The values, decoded from `source` if they are not yet.
    pub fn values(self, source: SampleSource<'_>) -> Result<Array2<f64>, ReadProblem> {
        match self.data {
            ChannelData::Values(v) => Ok(v),
            ChannelData::Raw(raw) => match source {
                SampleSource::Bytes(bytes) => raw.decode(bytes),
                SampleSource::File(path) => raw.decode_from(&mut std::io::BufReader::new(std::fs::File::open(path)?)),
            },
        }
    }
}

/// Everything a reader found in a file.
#[derive(Clone, Debug, PartialEq)]
pub struct Scan {
    /// The format detected.
    pub format: Format,
    /// The channels, in the file's order (at least one).
    pub channels: Vec<Channel>,
    /// Instrument metadata the reader found, as `(key, value)` text:
    /// instrument, date, scan rate, operator...
    pub metadata: Vec<(String, String)>,
    /// What the reader found worth saying (header fields, layout).
    pub notes: Vec<String>,
    /// What the reader had to assume; shown to the user.
    pub warnings: Vec<String>,
}

impl Scan {
    /// A file of `format` with no channel, metadata, note or warning yet.
    pub fn new(format: Format) -> Self {
        Scan { format, channels: Vec::new(), metadata: Vec::new(), notes: Vec::new(), warnings: Vec::new() }
    }

    /// A file of one channel.
    pub fn single(format: Format, channel: Channel) -> Self {
        Scan { channels: vec![channel], ..Scan::new(format) }
    }

    /// The scan with every text taken from the file made printable
    /// ([`crate::printable::escaped`]): channel names and units, metadata,
    /// notes and warnings. A channel whose name holds a control character
    /// is then chosen by the escaped name that `asperity info` shows.
    pub fn printable(mut self) -> Self {
        use crate::printable::escape_in_place as escape;
        for c in &mut self.channels {
            escape(&mut c.name);
            if let Some(unit) = &mut c.unit {
                escape(unit);
            }
        }
        for (key, value) in &mut self.metadata {
            escape(key);
            escape(value);
        }
        self.notes.iter_mut().chain(&mut self.warnings).for_each(escape);
        self
    }

    /// The index of the channel a command uses when none is asked for: the
    /// first whose name says it holds heights (Height, Topography, Z,
    /// ZSensor...) and whose values are lengths; else the first of lengths;
    /// else the first.
    pub fn default_channel(&self) -> usize {
        let lengths = || self.channels.iter().enumerate().filter(|(_, c)| c.quantity == Quantity::Length);
        lengths().find(|(_, c)| names_heights(&c.name)).or_else(|| lengths().next()).map_or(0, |(i, _)| i)
    }

    /// The index of the channel `selector` names: a channel of that exact
    /// name, else of that name in any case, else the index (from 0).
    pub fn find_channel(&self, selector: &str) -> Result<usize, ReadProblem> {
        let named = |eq: &dyn Fn(&str) -> bool| -> Vec<usize> {
            self.channels.iter().enumerate().filter(|(_, c)| eq(&c.name)).map(|(i, _)| i).collect()
        };
        let mut hits = named(&|n| n == selector);
        if hits.is_empty() {
            hits = named(&|n| n.eq_ignore_ascii_case(selector.trim()));
        }
        match hits.as_slice() {
            [one] => return Ok(*one),
            [_, _, ..] => {
                let list: Vec<String> = hits.iter().map(usize::to_string).collect();
                return Err(ReadProblem::NoChannel(format!(
                    "channels {} are all named '{selector}': give the index of the one to use",
                    list.join(", ")
                )));
            }
            [] => {}
        }
        match selector.trim().parse::<usize>() {
            Ok(i) if i < self.channels.len() => Ok(i),
            _ => Err(ReadProblem::NoChannel(format!(
                "no channel '{selector}' in this file; its channels are {}",
                self.channel_list()
            ))),
        }
    }

    /// `0 'Height' (nm), 1 'Phase' (deg)`: the channels for a message.
    pub fn channel_list(&self) -> String {
        let items: Vec<String> = self
            .channels
            .iter()
            .enumerate()
            .map(|(i, c)| match &c.unit {
                Some(u) => format!("{i} '{}' ({u})", c.name),
                None => format!("{i} '{}'", c.name),
            })
            .collect();
        items.join(", ")
    }

    /// The channel `selector` names (or the default one), decoded from
    /// `source` (the file this scan was read from), with the file's notes and
    /// warnings.
    pub fn into_map(self, selector: Option<&str>, source: SampleSource<'_>) -> Result<HeightMap, ReadProblem> {
        if self.channels.is_empty() {
            return Err(ReadProblem::NoData("the file holds no data channel".into()));
        }
        let index = match selector {
            Some(s) => self.find_channel(s)?,
            None => self.default_channel(),
        };
        self.into_channel(index, source)
    }

    /// The channel at `index` (from 0), decoded from `source`, with the
    /// file's notes and warnings.
    pub fn into_channel(mut self, index: usize, source: SampleSource<'_>) -> Result<HeightMap, ReadProblem> {
        if index >= self.channels.len() {
            return Err(ReadProblem::NoChannel(format!(
                "no channel {index} in this file; its channels are {}",
                self.channel_list()
            )));
        }
        let count = self.channels.len();
        let channel_list = self.channel_list();
        let channel = self.channels.swap_remove(index);
        if count > 1 {
            self.notes.push(format!("channel {index} '{}' of {count}", channel.name));
        }
        let (name, value_scale, pixel_size, integer, quantity, unit) = (
            channel.name.clone(),
            channel.value_scale,
            channel.pixel_size,
            channel.integer,
            channel.quantity,
            channel.unit.clone(),
        );
        Ok(HeightMap {
            values: channel.values(source)?,
            height_scale: value_scale,
            pixel_size,
            integer,
            format: self.format,
            notes: self.notes,
            warnings: self.warnings,
            quantity,
            channel: name,
            unit,
            channel_list,
        })
    }
}

impl From<HeightMap> for Scan {
    /// The file of one channel that `map` describes.
    fn from(map: HeightMap) -> Self {
        let channel = Channel {
            name: map.channel,
            data: ChannelData::Values(map.values),
            value_scale: map.height_scale,
            pixel_size: map.pixel_size,
            integer: map.integer,
            quantity: map.quantity,
            unit: map.unit,
        };
        Scan {
            format: map.format,
            channels: vec![channel],
            metadata: Vec::new(),
            notes: map.notes,
            warnings: map.warnings,
        }
    }
}

/// True for the names instruments give their height channels.
fn names_heights(name: &str) -> bool {
    let n: String = name.chars().filter(|c| c.is_alphanumeric()).flat_map(char::to_lowercase).collect();
    ["height", "topograph", "zsensor", "zaxis", "heightsensor"].iter().any(|w| n.contains(w))
        || matches!(n.as_str(), "z" | "default" | "heights")
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scan(channels: &[(&str, Quantity)]) -> Scan {
        Scan {
            format: Format::Tiff,
            channels: channels
                .iter()
                .map(|&(name, quantity)| Channel { quantity, ..Channel::heights(name, Array2::zeros((2, 2))) })
                .collect(),
            metadata: Vec::new(),
            notes: Vec::new(),
            warnings: Vec::new(),
        }
    }

    #[test]
    fn the_default_channel_is_the_first_that_holds_heights() {
        let s = scan(&[("Phase", Quantity::Other), ("Amplitude", Quantity::Length), ("ZSensor", Quantity::Length)]);
        assert_eq!(s.default_channel(), 2);
        let s = scan(&[("Phase", Quantity::Other), ("Amplitude", Quantity::Length)]);
        assert_eq!(s.default_channel(), 1);
        let s = scan(&[("Phase", Quantity::Other)]);
        assert_eq!(s.default_channel(), 0);
        // A channel named Height that is not a length is not heights.
        let s = scan(&[("Height", Quantity::Other), ("Scan forward (Z-Axis)", Quantity::Length)]);
        assert_eq!(s.default_channel(), 1);
    }

    #[test]
    fn channels_are_found_by_name_then_case_then_index() {
        let s = scan(&[("Height", Quantity::Length), ("Phase", Quantity::Other), ("2", Quantity::Length)]);
        assert_eq!(s.find_channel("Phase").unwrap(), 1);
        assert_eq!(s.find_channel("phase").unwrap(), 1);
        assert_eq!(s.find_channel("0").unwrap(), 0);
        // A channel named like an index is found by its name.
        assert_eq!(s.find_channel("2").unwrap(), 2);
        let e = s.find_channel("Friction").unwrap_err().to_string();
        assert!(e.contains("no channel 'Friction'") && e.contains("1 'Phase'"), "{e}");
        assert!(s.find_channel("3").is_err());
    }

    #[test]
    fn two_channels_of_one_name_need_the_index() {
        let s = scan(&[("Height", Quantity::Length), ("Height", Quantity::Length)]);
        let e = s.find_channel("Height").unwrap_err().to_string();
        assert!(e.contains("channels 0, 1") && e.contains("index"), "{e}");
        assert_eq!(s.find_channel("1").unwrap(), 1);
    }

    #[test]
    fn the_chosen_channel_becomes_the_map_and_is_named() {
        let s = scan(&[("Phase", Quantity::Other), ("Height", Quantity::Length)]);
        let m = s.clone().into_map(None, SampleSource::Bytes(&[])).unwrap();
        assert_eq!(m.channel, "Height");
        assert!(m.notes.iter().any(|n| n.contains("channel 1 'Height' of 2")), "{:?}", m.notes);
        let m = s.into_map(Some("Phase"), SampleSource::Bytes(&[])).unwrap();
        assert_eq!((m.channel.as_str(), m.quantity), ("Phase", Quantity::Other));
    }
}
