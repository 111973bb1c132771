//! The detector's one error type: every stage kernel and every driver
//! returns [`ObstacleError`], one variant per cause, each carrying the
//! numbers a caller needs to fix it. A row source's own error is kept
//! beside it by [`RowsError`].

use crate::image::ImageError;
use crate::scale_map::ScaleMapError;

/// A buffer, as named in [`ObstacleError::BuffersTooSmall`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum Buffer {
    /// [`super::Buffers::mask`], `width · height` bytes.
    Mask,
    /// [`super::Buffers::temp`], `width · height` bytes.
    Temp,
    /// [`super::Buffers::distance`], `width · height` entries.
    Distance,
    /// [`super::Buffers::labels`], `width · height` entries.
    Labels,
    /// The opening's column counts ([`super::Buffers::counts`]), `width`
    /// entries.
    Counts,
    /// The opening's row copy ([`super::Buffers::row`]), `width` bytes.
    Row,
    /// [`super::Buffers::seen`], as long as [`super::Buffers::parents`].
    Seen,
    /// A green lookup table ([`super::stages::colour::LUT_WORDS`] words).
    GreenLut,
    /// A hue–saturation table
    /// ([`super::stages::colour::HS_TABLE_ENTRIES`] entries).
    HsTable,
    /// The window of a bounded distance transform
    /// ([`super::stages::distance::window_len`]).
    DistanceWindow,
    /// The workspace's byte storage ([`super::workspace_bytes`]).
    WorkspaceBytes,
    /// The workspace's 16-bit storage ([`super::workspace_words`]).
    WorkspaceWords,
    /// A strip's mask windows ([`super::drivers::strips::strip_scratch_bytes`]).
    StripMask,
    /// The row driver's byte windows ([`super::drivers::rows::RowsLayout::bytes`]).
    RowsBytes,
    /// Its 16-bit windows, rows and tables
    /// ([`super::drivers::rows::RowsLayout::words`]).
    RowsWords,
    /// Its run ends, one entry per column.
    ColumnEnds,
}

impl Buffer {
    /// The buffer's name, as the error message gives it.
    pub fn name(self) -> &'static str {
        match self {
            Self::Mask => "mask",
            Self::Temp => "temp",
            Self::Distance => "distance",
            Self::Labels => "labels",
            Self::Counts => "counts",
            Self::Row => "row",
            Self::Seen => "seen",
            Self::GreenLut => "green lookup table",
            Self::HsTable => "hue–saturation table",
            Self::DistanceWindow => "distance window",
            Self::WorkspaceBytes => "workspace bytes",
            Self::WorkspaceWords => "workspace words",
            Self::StripMask => "strip mask",
            Self::RowsBytes => "row-driver bytes",
            Self::RowsWords => "row-driver words",
            Self::ColumnEnds => "column ends",
        }
    }
}

/// Why a frame, a row or a stage's input could not be processed.
#[derive(Clone, Copy, Debug, PartialEq)]
#[non_exhaustive]
pub enum ObstacleError {
    /// The frame is not a 3-channel image of the camera's size.
    FrameMismatch {
        /// The camera's width.
        width: u32,
        /// The camera's height.
        height: u32,
    },
    /// A stage's output (or second input) is not a single-channel image of
    /// its input's size.
    SizeMismatch {
        /// The input's width.
        width: u32,
        /// The input's height (rows asked for, for a bounded transform).
        height: u32,
    },
    /// The buffers were checked for frames of another size (theirs).
    BuffersMismatch {
        /// The width the buffers were checked for.
        width: u32,
        /// The height the buffers were checked for.
        height: u32,
    },
    /// The frame's layout is invalid.
    Image(ImageError),
    /// A buffer is smaller than the frame needs.
    BuffersTooSmall {
        /// The buffer that is short.
        buffer: Buffer,
        /// Elements it needs.
        needed: usize,
    },
    /// A setting is out of range (thresholds out of order, a negative
    /// range, a row layout of no rows…).
    InvalidConfig,
    /// The green lookup table was built for other thresholds than the config's.
    LutMismatch,
    /// The scale grid failed.
    ScaleMap(ScaleMapError),
    /// More provisional clusters than the label table holds.
    TooManyClusters {
        /// Entries of the table.
        capacity: usize,
    },
    /// A bounded distance transform was asked for rows that are empty or
    /// pass the mask's last row.
    RowsOutsideMask,
    /// [`super::detect_in_strips`] was given no strip scratch.
    NoStrips,
    /// A column met more clusters than its run-end list holds (row driver).
    TooManyEnds {
        /// The column.
        column: u32,
        /// Clusters a column holds.
        capacity: u32,
    },
    /// A row of another width than the camera's, or a row window the
    /// layout does not hold (row driver).
    RowWidth,
    /// More rows than a `u16` counts (row driver).
    TooManyRows,
    /// The row driver's distance reached its bound where the result needs
    /// the true distance (a line wider than the bound allows).
    Saturated {
        /// The pixel's column.
        column: u32,
        /// Its row.
        row: u32,
    },
    /// [`super::GreenMode::Auto`] was asked of buffers without field model
    /// storage ([`super::stages::field_model::FieldModelStorage`]).
    NoFieldModel,
}

impl core::fmt::Display for ObstacleError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            Self::FrameMismatch { width, height } => {
                write!(
                    f,
                    "the frame must be a {width}×{height} RGB image (the camera's size)"
                )
            }
            Self::SizeMismatch { width, height } => write!(
                f,
                "a stage's images must be single-channel and {width}×{height}, its input's size"
            ),
            Self::BuffersMismatch { width, height } => write!(
                f,
                "the buffers were made for {width}×{height} frames, not this frame's size"
            ),
            Self::Image(error) => write!(f, "frame: {error}"),
            Self::BuffersTooSmall { buffer, needed } => {
                write!(f, "the {} buffer needs {needed} entries", buffer.name())
            }
            Self::InvalidConfig => write!(f, "invalid obstacle detector settings"),
            Self::LutMismatch => write!(f, "the green lookup table was built for other thresholds"),
            Self::ScaleMap(error) => write!(f, "line-width map: {error}"),
            Self::TooManyClusters { capacity } => {
                write!(
                    f,
                    "more than {capacity} provisional clusters: raise the label table"
                )
            }
            Self::RowsOutsideMask => write!(f, "the distance rows must be within the mask"),
            Self::NoStrips => write!(f, "the strip driver needs at least one strip's scratch"),
            Self::TooManyEnds { column, capacity } => {
                write!(f, "column {column} meets more than {capacity} clusters")
            }
            Self::RowWidth => write!(f, "rows and row windows must have the camera's width"),
            Self::TooManyRows => write!(f, "more than 65 535 rows"),
            Self::Saturated { column, row } => write!(
                f,
                "the distance at ({column}, {row}) reached the row driver's bound: raise it"
            ),
            Self::NoFieldModel => write!(
                f,
                "[green] mode = \"auto\" needs the field model's storage; none was given"
            ),
        }
    }
}

impl core::error::Error for ObstacleError {}

impl From<ScaleMapError> for ObstacleError {
    fn from(error: ScaleMapError) -> Self {
        Self::ScaleMap(error)
    }
}

impl From<ImageError> for ObstacleError {
    fn from(error: ImageError) -> Self {
        Self::Image(error)
    }
}

/// Why [`super::detect_rows`] failed: the row source, or the detector.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum RowsError<E> {
    /// The row source failed.
    Source(E),
    /// The detector refused the frame.
    Detector(ObstacleError),
}

impl<E> From<ObstacleError> for RowsError<E> {
    fn from(error: ObstacleError) -> Self {
        Self::Detector(error)
    }
}

impl<E> From<ImageError> for RowsError<E> {
    fn from(error: ImageError) -> Self {
        Self::Detector(ObstacleError::Image(error))
    }
}

impl<E: core::fmt::Display> core::fmt::Display for RowsError<E> {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            Self::Source(error) => write!(f, "row source: {error}"),
            Self::Detector(error) => write!(f, "{error}"),
        }
    }
}

impl<E: core::fmt::Debug + core::fmt::Display> core::error::Error for RowsError<E> {}
