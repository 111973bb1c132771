//! Stages 5 and 6 after the labelling: the boundary scan (per scanned
//! column, each cluster's lowest pixel), the foot walk down through
//! non-green pixels to the object's real boundary, the projection to the
//! ground and the range filter into the bounded point list.

use super::distance::UNITS_PER_PX;
use crate::coords::{Ground, Pixel, Point2, Polar};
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
        config,
        width,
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
    config: &'a ObstacleConfig,
    width: u32,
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
        let Some(foot) = foot_off_line(
            self.geometry,
            self.config,
            x,
            y,
            start,
            foot,
            (self.width, self.height),
            |x, y| distance_at(x, y) == 0,
        ) else {
            return;
        };
        add_foot(self.geometry, self.config.max_range_m, x, foot, label, out);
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

/// The foot walk's end `foot` from survivor `(x, y)` (distance `start`),
/// lifted off a field line under the object ([`foot_above_line`], with the
/// line's band at that pixel); `None` for a foot beyond `config`'s range or
/// above the horizon, which gives no point (a lifted foot lies farther), so
/// that its line is not looked for. Both drivers call this, so their points
/// stay equal.
#[allow(clippy::too_many_arguments)]
pub(crate) fn foot_off_line(
    geometry: &CameraGeometry,
    config: &ObstacleConfig,
    x: u32,
    y: u32,
    start: u16,
    foot: f32,
    (width, height): (u32, u32),
    is_green: impl FnMut(u32, u32) -> bool,
) -> Option<f32> {
    ground_within(geometry, config.max_range_m, Point2::new(x as f32, foot))?;
    Some(match LineBand::at(geometry, x, y, config.line_width_m) {
        Some(band) => foot_above_line(x, y, start, foot, width, height, band, is_green),
        None => foot,
    })
}

/// Widest obstacle whose middle columns still find the line on both sides
/// of it, metres: a line under a wider one is found from its outer columns
/// only.
const LINE_REACH_M: f32 = 0.8;

/// A band thinner than this many times a line's thinnest band below a pixel
/// (the line across the camera's view) can be a line: lines up to about 70°
/// from across the view.
const LINE_OBLIQUE_FACTOR: f32 = 3.0;

/// What a field line below a pixel looks like: how many rows its band can
/// be high in one column, and how many columns to either side a line under
/// an object is looked for.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct LineBand {
    /// Rows of non-green a line's band can span in one column.
    pub(crate) rows: u32,
    /// Columns searched to either side.
    pub(crate) reach: u32,
}

impl LineBand {
    /// The band of a line `line_width_m` wide at pixel `(x, row)`; `None`
    /// where the pixel sees no ground or the scale there is not finite.
    pub(crate) fn at(
        geometry: &CameraGeometry,
        x: u32,
        row: u32,
        line_width_m: f32,
    ) -> Option<Self> {
        let scale = geometry
            .local_scale(Point2::new(x as f32, row as f32))
            .ok()?;
        // Moving one row down the image moves the ground point by J⁻¹·(0, 1);
        // a line's band is thinnest in the column when the line crosses that
        // direction at right angles: w / |J⁻¹·(0, 1)| rows.
        let ground_per_row = scale.jacobian.inverse() * glam::Vec2::Y;
        let thinnest = line_width_m / ground_per_row.length();
        let rows = LINE_OBLIQUE_FACTOR * thinnest + 2.0;
        let reach = LINE_REACH_M * scale.max_stretch_px_per_m + 8.0;
        if !(rows.is_finite() && reach.is_finite()) {
            return None;
        }
        // Saturating casts: a pixel near the horizon gives huge values.
        Some(Self {
            rows: rows as u32,
            reach: reach as u32,
        })
    }
}

/// The foot walk from survivor `(x, y)` (distance `start`) ended at `foot`,
/// half a row above green. When the last stretch of that walk is a field
/// line passing under the object, the foot is moved up to the line's far
/// edge: a line is thin on the ground, so it cannot be the object's base.
///
/// The line is found beside the object. To either side, the walk's green
/// row is followed column by column as the lower edge of a non-green band
/// (green below, non-green above, moving at most 2 rows a column) up to
/// `band.reach` columns, until a column where the row `band.rows + 1` above
/// that edge (or the first readable row, if that is lower) is green: the
/// line there is free of the object, and its top is the highest row of the
/// non-green run that ends at the edge. Inside the object a column costs
/// that one read beyond the edge's. The band's top and bottom in this column are
/// interpolated between the free columns found on both sides; if the bottom
/// is the walk's green row (within 2.5 rows), the foot becomes the band's
/// top row, never above `y` and rounded to half rows. A line found on one
/// side only, or none, leaves the foot as it is.
///
/// Why the top row's centre, not its upper boundary: the line's far edge
/// lies inside the band's top row when a pixel the line barely covers is
/// non-green already (the field model's seed calls blended edge pixels
/// non-green), and half a row below that row's upper boundary when half
/// coverage makes a pixel non-green (fixed thresholds). The centre is
/// within half a row of the edge in both cases and, where it errs, errs
/// towards the camera, in front of the object.
///
/// Reads only rows `y + 1 − start/5 ..= y + 2·(start/5) + 2` (those of the
/// walk, and as many above it as the survivor lies inside the object), so
/// that the row-streaming driver holds every row it reads.
#[allow(clippy::too_many_arguments)]
pub(crate) fn foot_above_line(
    x: u32,
    y: u32,
    start: u16,
    foot: f32,
    width: u32,
    height: u32,
    band: LineBand,
    mut is_green: impl FnMut(u32, u32) -> bool,
) -> f32 {
    // Only a walk that ended on green (half a row above it) can end on a line.
    let green_row = foot + 0.5;
    if libm::floorf(green_row) != green_row || green_row <= y as f32 {
        return foot;
    }
    let green_row = green_row as u32;
    let depth = (start / UNITS_PER_PX) as u32;
    let rows = (y + 1).saturating_sub(depth)..=(y + 2 * depth + 2).min(height.saturating_sub(1));
    let mut at = |column: u32, row: u32| -> Option<bool> {
        (column < width && rows.contains(&row)).then(|| is_green(column, row))
    };
    let Some(left) = free_band(x, false, green_row, band, *rows.start(), &mut at) else {
        return foot;
    };
    let Some(right) = free_band(x, true, green_row, band, *rows.start(), &mut at) else {
        return foot;
    };
    let t = (x - left.column) as f32 / (right.column - left.column) as f32;
    let lerp = |a: u32, b: u32| a as f32 + (b as f32 - a as f32) * t;
    let bottom = lerp(left.bottom, right.bottom);
    if (bottom - green_row as f32).abs() > 2.5 {
        return foot;
    }
    let top = lerp(left.top, right.top);
    let half_rows = libm::roundf((top - y as f32) * 2.0).max(0.0);
    (y as f32 + half_rows / 2.0).min(foot)
}

/// A column where a line's band is free of the object: its top row (the
/// first non-green) and its bottom (the first green row below it).
#[derive(Clone, Copy, Debug, PartialEq)]
struct FreeBand {
    column: u32,
    top: u32,
    bottom: u32,
}

/// [`foot_above_line`]'s search to one side (`right`: increasing columns)
/// from column `x`, whose band ends at `green_row`; `at` answers `None`
/// outside the rows and columns it may read.
fn free_band(
    x: u32,
    right: bool,
    green_row: u32,
    band: LineBand,
    first_readable: u32,
    at: &mut impl FnMut(u32, u32) -> Option<bool>,
) -> Option<FreeBand> {
    let mut bottom = green_row;
    for step in 1..=band.reach {
        let column = if right {
            x.checked_add(step)?
        } else {
            x.checked_sub(step)?
        };
        // The band's lower edge: green, with non-green above it.
        bottom = [0i64, -1, 1, -2, 2]
            .into_iter()
            .filter_map(|d| u32::try_from(bottom as i64 + d).ok())
            .find(|&row| {
                row >= 1 && at(column, row) == Some(true) && at(column, row - 1) == Some(false)
            })?;
        // Free: green `band.rows` above the lower edge (or at the first
        // readable row, if that is lower), one read a column inside the
        // object; then the band's top, the first non-green row up from it.
        let probe = bottom.saturating_sub(band.rows + 1).max(first_readable);
        if probe + 1 >= bottom || at(column, probe) != Some(true) {
            continue;
        }
        let top = (probe + 1..bottom - 1)
            .rev()
            .find(|&row| at(column, row) == Some(true))
            .map_or(probe + 1, |green| green + 1);
        return Some(FreeBand {
            column,
            top,
            bottom,
        });
    }
    None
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
    let Some((
        ground,
        Polar {
            distance_m,
            bearing_rad,
        },
    )) = ground_within(geometry, max_range_m, pixel)
    else {
        return;
    };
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

/// The ground point of a foot pixel and its polar form, if it lies within
/// `max_range_m` (`None` above the horizon or beyond).
fn ground_within(
    geometry: &CameraGeometry,
    max_range_m: f32,
    pixel: Point2<Pixel>,
) -> Option<(Point2<Ground>, Polar)> {
    let ground = geometry.pixel_to_ground(pixel).ok()?;
    let ground = Point2::<Ground>::new(ground.x(), ground.y());
    let polar = ground.polar();
    (polar.distance_m <= max_range_m).then_some((ground, polar))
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

    /// A 30-column mask, rows top to bottom: `#` non-green, `.` green, and
    /// the foot the lift gives for a walk down column 15 from row 8
    /// (distance 3 px: rows 6..=16 readable).
    fn lifted(rows: &[&str]) -> f32 {
        let mask: Vec<Vec<bool>> = rows
            .iter()
            .map(|row| row.bytes().map(|b| b == b'.').collect())
            .collect();
        let height = mask.len() as u32;
        let is_green = |x: u32, y: u32| mask[y as usize][x as usize];
        let (y, start) = (8, 3 * UNITS_PER_PX);
        let foot = walk_down(y, start, height, |below| is_green(15, below));
        let band = LineBand { rows: 4, reach: 12 };
        foot_above_line(15, y, start, foot, 30, height, band, is_green)
    }

    /// An object of columns 10..20 down to row 11; rows 12..15 (3 rows) a
    /// line across the view or not.
    fn object_over(line: &'static str, base: &'static str) -> Vec<&'static str> {
        let object = "..........##########..........";
        let mut rows = std::vec![object; 12];
        rows.extend([line; 3]);
        rows.extend([base; 5]);
        rows
    }

    #[test]
    fn a_line_under_an_object_is_not_its_base() {
        let green = "..............................";
        // The walk crosses the line to its near edge (row 14, foot 14.5);
        // the line, free on both sides, ends at the object's base: the foot
        // is the line's top row, 12.
        let line = "##############################";
        assert_eq!(lifted(&object_over(line, green)), 12.0);
        // A line at a slant: its far edge interpolated, row 12 at column 15.
        let mut slanted = object_over(line, green);
        slanted[11] = "#########.##########..........";
        slanted[14] = "..........##########.#########";
        assert_eq!(lifted(&slanted), 12.0);
    }

    #[test]
    fn an_object_that_reaches_the_green_keeps_its_foot() {
        let green = "..............................";
        let object = "..........##########..........";
        // No line: the object's own base at row 14.
        assert_eq!(lifted(&object_over(object, green)), 14.5);
        // A line on one side only, ending under the object.
        assert_eq!(
            lifted(&object_over("##################............", green)),
            14.5
        );
        // Beside the object a band taller than a line's (4 rows): another
        // object, not a line.
        let mut tall = object_over("##############################", green);
        tall[10] = "##############################";
        tall[11] = "##############################";
        assert_eq!(lifted(&tall), 14.5);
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
