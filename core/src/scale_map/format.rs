//! How samples become stored fixed-point values, per map (S or L). Private
//! to the scale map: the formats themselves are documented in its module
//! doc.

use super::grid::Sample;
use super::{LINE_WIDTH_FRAC_BITS, NO_GROUND_LINE_WIDTH, NO_GROUND_SCALE, SCALE_FRAC_BITS};

/// One fixed-point output map: how node samples become stored values.
pub trait MapFormat {
    /// The stored element.
    type Value: Copy;
    /// Fractional bits of the format.
    const FRAC_BITS: u32;
    /// The value of a pixel that sees no ground.
    const NO_GROUND: Self::Value;
    /// The sample's value in this map, map units.
    fn sample_value(sample: &Sample) -> f32;
    /// From a raw fixed-point number with `FRAC_BITS` fractional bits, below
    /// the sentinel.
    fn from_raw(raw: i64) -> Self::Value;
}

/// S: `u32`, Q16.16 px/m.
pub struct ScaleFormat;
/// L: `u16`, Q10.6 px.
pub struct LineWidthFormat;

impl MapFormat for ScaleFormat {
    type Value = u32;
    const FRAC_BITS: u32 = SCALE_FRAC_BITS;
    const NO_GROUND: u32 = NO_GROUND_SCALE;
    fn sample_value(sample: &Sample) -> f32 {
        sample.scale
    }
    #[inline(always)]
    fn from_raw(raw: i64) -> u32 {
        raw.clamp(0, (NO_GROUND_SCALE - 1) as i64) as u32
    }
}

impl MapFormat for LineWidthFormat {
    type Value = u16;
    const FRAC_BITS: u32 = LINE_WIDTH_FRAC_BITS;
    const NO_GROUND: u16 = NO_GROUND_LINE_WIDTH;
    fn sample_value(sample: &Sample) -> f32 {
        sample.line_width
    }
    #[inline(always)]
    fn from_raw(raw: i64) -> u16 {
        raw.clamp(0, (NO_GROUND_LINE_WIDTH - 1) as i64) as u16
    }
}

/// Extra fractional bits carried through interpolation, dropped (rounded) on store.
pub const EXTRA_BITS: u32 = 16;

/// A sample's value in format `F` with [`EXTRA_BITS`] more fractional bits.
pub fn to_fixed<F: MapFormat>(sample: &Sample) -> i64 {
    (F::sample_value(sample) * (1u64 << (F::FRAC_BITS + EXTRA_BITS)) as f32) as i64
}
