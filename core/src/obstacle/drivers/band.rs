//! The band of rows the pixel stages process, and the proof that it gives
//! the whole frame's survivors.

use crate::obstacle::stages::distance::UNITS_PER_PX;
use crate::obstacle::ObstacleConfig;

/// Rows of the guard band above the first ground row that the distance
/// transform covers: a source of green up to this far above the ground still
/// counts. Any number gives exact survivors (the line removal proves the band
/// or the frame is run whole); 16 rows hold on every fixture and pose.
pub const BAND_GUARD_ROWS: u32 = 16;

/// The rows the pixel stages process. Pixels above the horizon never
/// survive, so the green filter, the opening and the distance transform run
/// from a little above the scale grid's first ground row down:
/// `distance_start` is that row less [`BAND_GUARD_ROWS`], `mask_start` lies
/// another opening reach (2 × radius) above it, so the opened mask is the
/// whole frame's from `distance_start` on.
///
/// Within the band a distance is the one to the nearest green pixel in the
/// band. It equals the whole frame's wherever the nearest green lies in the
/// band, and is larger otherwise; then the whole frame's distance is at least
/// 5 units per row between the pixel and the band's first row (every chamfer
/// step costs at least 5 a row). So a pixel's survival is the whole frame's
/// when its dead threshold (the largest distance that does not survive) is
/// below that: [`Band::decides`]. The line removal checks it span by span;
/// where it fails, the frame runs again whole. Survivors, clusters and
/// obstacles are therefore exactly those of the whole frame (the boundary
/// scan's foot walk is bounded by the band's distance, which can only be
/// longer).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct Band {
    pub(crate) mask_start: u32,
    pub(crate) distance_start: u32,
}

impl Band {
    pub(crate) const WHOLE_FRAME: Band = Band {
        mask_start: 0,
        distance_start: 0,
    };

    /// The band for a first ground row (`None`: no ground, no rows).
    pub(crate) fn below(
        first_ground_row: Option<u32>,
        height: u32,
        config: &ObstacleConfig,
    ) -> Self {
        let distance_start = first_ground_row.map_or(height, |row| {
            row.min(height).saturating_sub(BAND_GUARD_ROWS)
        });
        Band {
            mask_start: distance_start.saturating_sub(2 * config.opening_radius),
            distance_start,
        }
    }

    /// Whether a span of row `y` whose largest dead distance is
    /// `largest_dead` (`None`: no ground) is decided as on the whole frame.
    pub(crate) fn decides(&self, y: u32, largest_dead: Option<u32>) -> bool {
        let Some(largest_dead) = largest_dead else {
            return true;
        };
        self.distance_start == 0
            || (y >= self.distance_start
                && largest_dead < (UNITS_PER_PX as u32).saturating_mul(y + 1 - self.distance_start))
    }
}
