//! Errors of mission files: every error names the file, the place in it
//! (`segment[3] (takeoff)`, then the field) and the reason.

use std::fmt;
use std::path::PathBuf;

/// A segment of a mission file as messages name it: `segment[3] (takeoff)`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SegmentRef {
    /// Position in the file's list of `[[segment]]` tables, from 0 (also the segment id).
    pub index: usize,
    /// The segment's `kind` as written, when it is a string.
    pub kind: Option<String>,
}

impl fmt::Display for SegmentRef {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "segment[{}]", self.index)?;
        match &self.kind {
            Some(kind) => write!(f, " ({kind})"),
            None => Ok(()),
        }
    }
}

/// Where in a mission file an error sits; empty when it concerns the whole file.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct Place {
    /// The segment, if the error is inside one.
    pub segment: Option<SegmentRef>,
    /// The key, e.g. `height_m` (or a top-level key such as `segment`).
    pub field: Option<String>,
}

/// Written as a message prefix: each part followed by `": "`, e.g.
/// `segment[3] (takeoff): height_m: `; nothing for an empty place.
impl fmt::Display for Place {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if let Some(segment) = &self.segment {
            write!(f, "{segment}: ")?;
        }
        if let Some(field) = &self.field {
            write!(f, "{field}: ")?;
        }
        Ok(())
    }
}

/// A mission file that could not be used.
#[derive(Debug, thiserror::Error)]
pub enum MissionError {
    /// The file could not be read.
    #[error("{file}: cannot read: {source}")]
    Read {
        /// The file.
        file: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// The file is not valid TOML, a value has the wrong type, or a key or
    /// segment kind is unknown.
    #[error("{file}: {place}{message}")]
    Toml {
        /// The file.
        file: PathBuf,
        /// The segment and key the parser stopped at, when it stopped inside one.
        place: Place,
        /// The parser's message, with the line, column and the offending text.
        message: String,
    },
    /// A segment or the mission as a whole cannot be flown as written.
    #[error("{file}: {place}{reason}")]
    Invalid {
        /// The file.
        file: PathBuf,
        /// The segment and field at fault.
        place: Place,
        /// Why it cannot be used.
        reason: String,
    },
}
