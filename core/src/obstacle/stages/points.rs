//! Stages 5 and 6 after the labelling: the boundary scan (per scanned
//! column, each cluster's lowest pixel), the foot walk down through
//! non-green pixels to the object's real boundary, the projection to the
//! ground and the range filter into the bounded point list.

use super::distance::UNITS_PER_PX;
use crate::coords::{Ground, Point2, Polar};
use crate::image::Image;
use crate::obstacle::{ObstacleConfig, ObstaclePoint, Obstacles};
use crate::projection::CameraGeometry;

/// Scanned columns a group of the boundary scan reads side by side.
pub(crate) const SCAN_LANES: usize = 8;

/// New clusters a column of a group may meet before the group is scanned
/// column by column instead.
pub(crate) const SCAN_LANE_EVENTS: usize = 16;

/// The clusters one column of a group met: `(row, label)` of each one's
/// lowest pixel, bottom to top.
pub(crate) type LaneEvents = heapless::Vec<(u32, u16), SCAN_LANE_EVENTS>;

/// For each scanned column, bottom to top, the lowest pixel of each cluster;
/// moved down through non-green pixels to the object's boundary, projected,
/// and kept within range. Points come out column by column, each column
/// bottom to top.
///
/// Adjacent columns go in groups of [`SCAN_LANES`], read a row of the group
/// at a time: a row whose labels all equal the row below's, the common case
/// inside clusters and on the field, costs one comparison. Each lane notes
/// the clusters it meets, bottom to top; the points are then made lane by
/// lane, so the order is the column-by-column order. A group with a column
/// that meets more than [`SCAN_LANE_EVENTS`] clusters, the last columns that
/// make no whole group, and every column when `column_step` > 1 are scanned
/// a column at a time (`seen` marks the clusters a column has met).
///
/// With `saturation`, the distance image saturates there (the strip
/// engine): returns whether a cluster's lowest pixel had the saturated
/// distance, so that its foot walk, which needs the true one, can run again.
#[allow(clippy::too_many_arguments)]
pub(crate) fn scan_boundaries<CL, CD, const N: usize, const K: usize>(
    labels: &Image<CL, u16>,
    rows: core::ops::Range<u32>,
    distance: &Image<CD, u16>,
    saturation: Option<u16>,
    geometry: &CameraGeometry,
    config: &ObstacleConfig,
    seen: &mut [u16],
    out: &mut Obstacles<N, K>,
) -> bool
where
    CL: AsRef<[u16]>,
    CD: AsRef<[u16]>,
{
    let (width, height) = (labels.width(), labels.height());
    seen.fill(0);
    // Outside `rows` every label is 0.
    let (stride, data) = (labels.stride(), labels.as_slice());
    let rows = rows.start..rows.end.min(height);
    let step = config.column_step.max(1);
    let scanned = width.div_ceil(step);
    let foot = FootWalk {
        distance,
        geometry,
        max_range_m: config.max_range_m,
        height,
        saturation,
        saturated: core::cell::Cell::new(false),
    };
    // Groups read adjacent columns: with a column step, one column at a time.
    let whole_groups = if step == 1 {
        scanned / SCAN_LANES as u32
    } else {
        0
    };
    for group in 0..whole_groups {
        let first = group * SCAN_LANES as u32;
        let lane_x = |lane: usize| first + lane as u32;
        match group_events(data, stride, rows.clone(), first) {
            Some(lanes) => {
                for (lane, events) in lanes.iter().enumerate() {
                    for &(y, label) in events {
                        foot.add_point(lane_x(lane), y, label, out);
                    }
                }
            }
            None => {
                for lane in 0..SCAN_LANES {
                    scan_column(data, stride, rows.clone(), lane_x(lane), seen, &foot, out);
                }
            }
        }
    }
    for column in whole_groups * SCAN_LANES as u32..scanned {
        scan_column(data, stride, rows.clone(), column * step, seen, &foot, out);
    }
    foot.saturated.get()
}

/// The clusters each column of a group meets, bottom to top, as `(row,
/// label)` of their lowest pixel; `None` when a column meets more than
/// [`SCAN_LANE_EVENTS`] (or the group leaves the buffer).
pub(crate) fn group_events(
    data: &[u16],
    stride: usize,
    rows: core::ops::Range<u32>,
    first: u32,
) -> Option<[LaneEvents; SCAN_LANES]> {
    let mut lanes: [LaneEvents; SCAN_LANES] = core::array::from_fn(|_| heapless::Vec::new());
    // Below the scanned rows every label is 0.
    let mut below: &[u16; SCAN_LANES] = &[0; SCAN_LANES];
    for y in rows.rev() {
        let start = y as usize * stride + first as usize;
        let row: &[u16; SCAN_LANES] = data.get(start..start + SCAN_LANES)?.try_into().ok()?;
        if row != below {
            for ((events, &label), &under) in lanes.iter_mut().zip(row).zip(below) {
                if label != under && label != 0 && events.iter().all(|&(_, met)| met != label) {
                    events.push((y, label)).ok()?;
                }
            }
        }
        below = row;
    }
    Some(lanes)
}

/// One column bottom to top: the lowest pixel of each cluster it meets.
fn scan_column<CD: AsRef<[u16]>, const N: usize, const K: usize>(
    data: &[u16],
    stride: usize,
    rows: core::ops::Range<u32>,
    x: u32,
    seen: &mut [u16],
    foot: &FootWalk<'_, CD>,
    out: &mut Obstacles<N, K>,
) {
    // Columns are remembered as x + 1 (0 = never), modulo 2¹⁶.
    let column_mark = (x as u16).wrapping_add(1);
    let column = data.get(x as usize..).unwrap_or_default();
    let label_at = |y: u32| column.get(y as usize * stride).copied().unwrap_or(0);
    let mut below = 0;
    for y in rows.rev() {
        let label = label_at(y);
        let same_as_below = label == below;
        below = label;
        if label == 0 || same_as_below {
            continue;
        }
        let Some(mark) = seen.get_mut(label as usize) else {
            continue;
        };
        if *mark == column_mark {
            continue;
        }
        *mark = column_mark;
        foot.add_point(x, y, label, out);
    }
}

/// From a cluster's lowest pixel in a column to an obstacle point.
struct FootWalk<'a, CD> {
    distance: &'a Image<CD, u16>,
    geometry: &'a CameraGeometry,
    max_range_m: f32,
    height: u32,
    /// Where the distance image saturates, if it does.
    saturation: Option<u16>,
    /// Whether a walk started at the saturated distance.
    saturated: core::cell::Cell<bool>,
}

impl<CD: AsRef<[u16]>> FootWalk<'_, CD> {
    /// Walks down from survivor `(x, y)` of cluster `label` to the object's
    /// boundary, projects it, and adds the point if it lies within range.
    fn add_point<const N: usize, const K: usize>(
        &self,
        x: u32,
        y: u32,
        label: u16,
        out: &mut Obstacles<N, K>,
    ) {
        let distance_at = |x: u32, y: u32| self.distance.get(x, y).copied().unwrap_or(0);
        let start = distance_at(x, y);
        if self.saturation == Some(start) {
            self.saturated.set(true);
        }
        let foot = walk_down(y, start, self.height, |below| distance_at(x, below) == 0);
        add_foot(self.geometry, self.max_range_m, x, foot, label, out);
    }
}

/// The foot walk from a cluster's lowest pixel in a column, row `y`, whose
/// distance to green is `start` (1/5 px): the survivor lies about that far
/// inside the object, so the walk goes down (at most twice that, plus
/// 2 px) through non-green pixels to the first green one (`is_green(row)`)
/// and returns the foot row: half a pixel above the green one, the last row
/// walked, or `y` in the frame's last row.
pub(crate) fn walk_down(
    y: u32,
    start: u16,
    height: u32,
    mut is_green: impl FnMut(u32) -> bool,
) -> f32 {
    let walk_limit = 2 * (start / UNITS_PER_PX) as u32 + 2;
    let mut foot = y as f32;
    for step in 1..=walk_limit {
        let below = y + step;
        if below >= height {
            break;
        }
        if is_green(below) {
            // The boundary lies between the last non-green pixel and the green one.
            foot = below as f32 - 0.5;
            break;
        }
        foot = below as f32;
    }
    foot
}

/// Projects the foot `(x, foot)` of cluster `label` to the ground and adds
/// it to `out` if it lies within `max_range_m` (above the horizon: dropped).
pub(crate) fn add_foot<const N: usize, const K: usize>(
    geometry: &CameraGeometry,
    max_range_m: f32,
    x: u32,
    foot: f32,
    label: u16,
    out: &mut Obstacles<N, K>,
) {
    let pixel = Point2::new(x as f32, foot);
    let Ok(ground) = geometry.pixel_to_ground(pixel) else {
        return;
    };
    let ground = Point2::<Ground>::new(ground.x(), ground.y());
    let Polar {
        distance_m,
        bearing_rad,
    } = ground.polar();
    if distance_m > max_range_m {
        return;
    }
    out.free_space.add(bearing_rad, distance_m);
    let point = ObstaclePoint {
        pixel,
        ground,
        distance_m,
        bearing_rad,
        cluster: label,
        shadow: false,
    };
    if out.points.push(point).is_err() {
        out.dropped_points += 1;
    }
}

#[cfg(test)]
mod tests {
    use std::vec::Vec;

    use super::*;

    /// Each column's clusters bottom to top, brute force: `(row, label)` of
    /// the first pixel of each label met.
    fn column_events(
        labels: &[u16],
        width: usize,
        rows: core::ops::Range<u32>,
        x: usize,
    ) -> Vec<(u32, u16)> {
        let mut events: Vec<(u32, u16)> = Vec::new();
        for y in rows.rev() {
            let label = labels[y as usize * width + x];
            if label != 0 && events.iter().all(|&(_, met)| met != label) {
                events.push((y, label));
            }
        }
        events
    }

    proptest::proptest! {
        /// A group's lanes hold each column's clusters in the order a column
        /// scan meets them, or the group gives up (a column with more than
        /// `SCAN_LANE_EVENTS` clusters).
        #[test]
        fn group_scan_meets_what_each_column_meets(
            labels in proptest::collection::vec(0u16..40, 16 * 48),
            sparse in proptest::bool::ANY,
            start in 0u32..24,
        ) {
            // Sparse: mostly background, in runs, as real labels are.
            let labels: Vec<u16> = labels
                .iter()
                .enumerate()
                .map(|(i, &l)| if sparse && (l % 5 != 0 || (i / 16) % 3 == 0) { 0 } else { l / 2 })
                .collect();
            let rows = start..48;
            for first in [0u32, 8] {
                let expected: Vec<Vec<(u32, u16)>> = (0..SCAN_LANES)
                    .map(|lane| column_events(&labels, 16, rows.clone(), first as usize + lane))
                    .collect();
                match group_events(&labels, 16, rows.clone(), first) {
                    Some(lanes) => {
                        for (lane, events) in lanes.iter().enumerate() {
                            proptest::prop_assert_eq!(&events[..], &expected[lane][..]);
                        }
                    }
                    None => proptest::prop_assert!(
                        expected.iter().any(|events| events.len() > SCAN_LANE_EVENTS)
                    ),
                }
            }
        }
    }
}
