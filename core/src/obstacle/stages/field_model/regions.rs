//! The field model's regions: union-find over the thumbnail's cells, then
//! which regions are field (see the parent module for the rules).
//!
//! Union by smallest index keeps every parent at or before its child, so one
//! forward pass flattens the forest and a second numbers the regions in
//! place (`labels` ends holding dense region numbers). `sizes` first counts
//! the cells of each region, then maps a region to its slot among the
//! candidates; `flags` carries each cell's seed and field bits.

use super::{
    FieldModelSummary, Layout, FIELD, HUE_MARGIN, MAX_CANDIDATES, MAX_TOP_TENTHS, MERGE_DISTANCE,
    MIN_BORDER_EDGES, MIN_DEPTH_M, MIN_REGION_CELLS, MIN_WIDTH_M, SEED, SEED_REGION_FRACTION,
};
use crate::coords::Point2;
use crate::obstacle::stages::colour::{rgb_to_hsv, GreenThresholds};
use crate::obstacle::stages::field_colour::S_FLOOR;
use crate::projection::CameraGeometry;

/// The per-cell arrays the regions are found in, at least as long as the
/// layout's cells.
pub(super) struct Scratch<'a> {
    pub(super) labels: &'a mut [u16],
    pub(super) sizes: &'a mut [u16],
    pub(super) flags: &'a mut [u8],
}

/// Marks a seed region's entry in `sizes`.
const SEED_REGION: u16 = 1 << 15;
/// Marks a region that reaches the bottom row.
const BOTTOM_REGION: u16 = 1 << 14;
/// The cell count of an entry of `sizes` (below both marks: the layout
/// never holds more than [`super::MAX_CELLS`] cells).
const COUNT: u16 = BOTTOM_REGION - 1;
/// A region's slot in `sizes` once classified: field.
const FIELD_REGION: u16 = u16::MAX;
/// Neither field nor a candidate.
const OTHER_REGION: u16 = u16::MAX - 1;

/// What is known of one candidate region.
#[derive(Clone, Copy, Default)]
struct Candidate {
    region: u16,
    column_runs: u16,
    top_runs: u16,
    deep_runs: u16,
    border_edges: u16,
    /// Sums of its cells' colours, and its cells.
    colour_sums: [u32; 3],
    cells: u32,
    /// The lowest cell (column, row) of its leftmost and rightmost columns.
    left_foot: (u32, u32),
    right_foot: (u32, u32),
    width_m: f32,
}

fn colour_distance(a: [u8; 3], b: [u8; 3]) -> u16 {
    a.iter().zip(b).map(|(&a, b)| a.abs_diff(b) as u16).sum()
}

fn find(parents: &[u16], mut cell: u16) -> u16 {
    // Parents never point forward, so this ends; `get` keeps it panic-free.
    while let Some(&parent) = parents.get(cell as usize) {
        if parent == cell {
            break;
        }
        cell = parent;
    }
    cell
}

fn union(parents: &mut [u16], a: u16, b: u16) {
    let (a, b) = (find(parents, a), find(parents, b));
    let (low, high) = (a.min(b), a.max(b));
    if let Some(parent) = parents.get_mut(high as usize) {
        *parent = low;
    }
}

/// Ground distance between two pixels, metres; `None` where either sees no
/// ground.
fn ground_distance(geometry: &CameraGeometry, a: (u32, u32), b: (u32, u32)) -> Option<f32> {
    let point = |(x, y): (u32, u32)| geometry.pixel_to_ground(Point2::new(x as f32, y as f32));
    let (a, b) = (point(a).ok()?, point(b).ok()?);
    let distance = libm::hypotf(a.x() - b.x(), a.y() - b.y());
    distance.is_finite().then_some(distance)
}

/// Whether a candidate's mean colour is the field's under other light:
/// shade or a brighter light keeps the carpet's hue (within [`HUE_MARGIN`]
/// of the seed's window, saturated), sunlight washes it out towards white
/// (unsaturated, and at least halfway from the seed field's mean brightness
/// `field_value` to white). Black, grey near the field's brightness (a
/// wall, a board) and colours of other hues are not carpet.
fn carpet_in_other_light(candidate: &Candidate, seed: &GreenThresholds, field_value: u8) -> bool {
    let cells = candidate.cells.max(1);
    let [r, g, b] = candidate.colour_sums.map(|sum| (sum / cells) as u8);
    let hsv = rgb_to_hsv(r, g, b);
    if hsv.s >= S_FLOOR {
        let low = seed.h_min.saturating_sub(HUE_MARGIN);
        let high = seed.h_max.saturating_add(HUE_MARGIN);
        (low..=high).contains(&hsv.h)
    } else {
        hsv.v as u16 >= (field_value as u16 + 255).div_ceil(2)
    }
}

/// Finds the field cells of `thumbnail` (`layout.cells()` colours) and sets
/// their [`FIELD`] flag.
pub(super) fn find_field(
    layout: &Layout,
    thumbnail: &[[u8; 3]],
    seed: &GreenThresholds,
    geometry: &CameraGeometry,
    scratch: Scratch<'_>,
) -> FieldModelSummary {
    let cells = layout.cells().min(thumbnail.len());
    let (Some(labels), Some(sizes), Some(flags)) = (
        scratch.labels.get_mut(..cells),
        scratch.sizes.get_mut(..cells),
        scratch.flags.get_mut(..cells),
    ) else {
        return FieldModelSummary::default();
    };
    let columns = layout.columns as usize;
    // 1. Seeds, and the regions.
    for ((flags, &[r, g, b]), (index, label)) in flags
        .iter_mut()
        .zip(thumbnail)
        .zip(labels.iter_mut().enumerate())
    {
        *flags = if seed.is_green(r, g, b) { SEED } else { 0 };
        *label = index as u16;
    }
    for index in 0..cells {
        let neighbours = [
            (index % columns + 1 < columns).then_some(index + 1),
            (index + columns < cells).then_some(index + columns),
        ];
        for other in neighbours.into_iter().flatten() {
            let joins = match (flags[index] & SEED != 0, flags[other] & SEED != 0) {
                (true, true) => true,
                (false, false) => {
                    colour_distance(thumbnail[index], thumbnail[other]) <= MERGE_DISTANCE
                }
                _ => false,
            };
            if joins {
                union(labels, index as u16, other as u16);
            }
        }
    }
    // 2. Flatten, number the regions in place, count their cells; mark the
    // regions that reach the bottom row (the ground nearest the robot).
    let mut regions = 0u16;
    let bottom_row = cells.saturating_sub(columns);
    for index in 0..cells {
        let parent = labels[index] as usize;
        if parent == index {
            sizes[regions as usize] = if flags[index] & SEED != 0 {
                SEED_REGION
            } else {
                0
            };
            labels[index] = regions;
            regions += 1;
        } else {
            // The parent came first: it already holds its region's number.
            labels[index] = labels[parent];
        }
        sizes[labels[index] as usize] += 1;
        if index >= bottom_row {
            sizes[labels[index] as usize] |= BOTTOM_REGION;
        }
    }
    let regions = regions as usize;
    // 3. Seed regions of a fiftieth of the largest are field, and those on
    // the ground nearest the robot (the bottom row: a band of sunlight or
    // shade across the view may cut them off from the rest); other regions
    // of enough cells are candidates, up to the table's size.
    let largest_seed = sizes[..regions]
        .iter()
        .filter(|&&size| size & SEED_REGION != 0)
        .map(|&size| size & COUNT)
        .max()
        .unwrap_or(0);
    let seed_floor = (largest_seed / SEED_REGION_FRACTION).max(MIN_REGION_CELLS);
    let mut candidates = [Candidate::default(); MAX_CANDIDATES];
    let mut candidate_count = 0usize;
    let mut unexamined = 0u16;
    for (region, size) in sizes[..regions].iter_mut().enumerate() {
        let (seed, bottom, count) = (
            *size & SEED_REGION != 0,
            *size & BOTTOM_REGION != 0,
            *size & COUNT,
        );
        let large = count >= seed_floor || (bottom && count >= MIN_REGION_CELLS);
        *size = if seed && large && largest_seed >= MIN_REGION_CELLS {
            FIELD_REGION
        } else if !seed && count >= MIN_REGION_CELLS {
            match candidates.get_mut(candidate_count) {
                Some(candidate) => {
                    candidate.region = region as u16;
                    candidate_count += 1;
                    (candidate_count - 1) as u16
                }
                None => {
                    unexamined += 1;
                    OTHER_REGION
                }
            }
        } else {
            OTHER_REGION
        };
    }
    let slot = |index: usize| sizes[labels[index] as usize];
    for (index, flags) in flags.iter_mut().enumerate() {
        if slot(index) == FIELD_REGION {
            *flags |= FIELD;
        }
    }
    let candidates = &mut candidates[..candidate_count];
    // The seed field's mean brightness, and each candidate's colour.
    let (mut field_value, mut field_count) = (0u64, 0u64);
    for (index, &[r, g, b]) in thumbnail[..cells].iter().enumerate() {
        let here = slot(index);
        if here == FIELD_REGION {
            field_value += r.max(g).max(b) as u64;
            field_count += 1;
        } else if let Some(candidate) = candidates.get_mut(here as usize) {
            for (sum, value) in candidate.colour_sums.iter_mut().zip([r, g, b]) {
                *sum += value as u32;
            }
            candidate.cells += 1;
        }
    }
    let field_value = (field_value / field_count.max(1)) as u8;
    // 4. The candidates' shape: edges shared with field, runs down each
    // column (their depth on the ground, whether they start at the first
    // ground row), runs along each row (their width on the ground).
    for index in 0..cells {
        let here = slot(index);
        if here as usize >= candidates.len() {
            continue;
        }
        let neighbours = [
            (index % columns > 0).then(|| index - 1),
            (index % columns + 1 < columns).then_some(index + 1),
            index.checked_sub(columns),
            (index + columns < cells).then_some(index + columns),
        ];
        let edges = neighbours
            .into_iter()
            .flatten()
            .filter(|&other| flags[other] & FIELD != 0)
            .count() as u16;
        if let Some(candidate) = candidates.get_mut(here as usize) {
            candidate.border_edges = candidate.border_edges.saturating_add(edges);
        }
    }
    let (step, last_y) = (layout.step, layout.height - 1);
    for column in 0..layout.columns {
        let mut row = 0;
        while row < layout.rows {
            let here = slot((row * layout.columns + column) as usize);
            let start = row;
            while row < layout.rows && slot((row * layout.columns + column) as usize) == here {
                row += 1;
            }
            if here as usize >= candidates.len() {
                continue;
            }
            let (x, top) = layout.pixel(column, start);
            let bottom = (layout.pixel(column, row - 1).1 + step - 1).min(last_y);
            // A run that leaves the ground counts as deep.
            let deep =
                ground_distance(geometry, (x, top), (x, bottom)).is_none_or(|d| d >= MIN_DEPTH_M);
            // It reaches the horizon where the cell above it sees no ground
            // (or the frame's top cuts it).
            let reaches = start == 0 || {
                let (x, above) = layout.pixel(column, start - 1);
                !geometry.sees_ground(Point2::new(x as f32, above as f32))
            };
            let Some(candidate) = candidates.get_mut(here as usize) else {
                continue;
            };
            candidate.column_runs += 1;
            candidate.top_runs += reaches as u16;
            candidate.deep_runs += deep as u16;
            // The feet: the lowest cell of the leftmost and rightmost column
            // (columns come in order, so the first run is in the leftmost).
            let foot = (column, row - 1);
            if candidate.column_runs == 1 {
                candidate.left_foot = foot;
                candidate.right_foot = foot;
            } else {
                if column == candidate.left_foot.0 {
                    candidate.left_foot.1 = candidate.left_foot.1.max(foot.1);
                }
                if column == candidate.right_foot.0 {
                    candidate.right_foot.1 = candidate.right_foot.1.max(foot.1);
                } else {
                    candidate.right_foot = foot;
                }
            }
        }
    }
    // The width between the feet, on the ground: an upright body's is its
    // own, not that of the far ground its upper rows would project to.
    for candidate in candidates.iter_mut() {
        let (left, left_y) = layout.pixel(candidate.left_foot.0, candidate.left_foot.1);
        let (right, right_y) = layout.pixel(candidate.right_foot.0, candidate.right_foot.1);
        let right = (right + step - 1).min(layout.width - 1);
        let bottom = |y: u32| (y + step - 1).min(last_y);
        candidate.width_m =
            ground_distance(geometry, (left, bottom(left_y)), (right, bottom(right_y)))
                .unwrap_or(0.0);
    }
    // 5. Admission.
    let mut admitted = 0u16;
    for candidate in candidates.iter() {
        let flat = 10 * candidate.top_runs <= MAX_TOP_TENTHS * candidate.column_runs;
        let deep = 2 * candidate.deep_runs >= candidate.column_runs;
        let lit = carpet_in_other_light(candidate, seed, field_value);
        log::trace!(
            "field model: region {} of {} column runs, {} reaching the horizon, {} deep, \
             {} edges with field, {:.2} m wide, feet {:?} {:?}, carpet's colour: {}",
            candidate.region,
            candidate.column_runs,
            candidate.top_runs,
            candidate.deep_runs,
            candidate.border_edges,
            candidate.width_m,
            candidate.left_foot,
            candidate.right_foot,
            lit
        );
        if flat
            && deep
            && lit
            && candidate.border_edges >= MIN_BORDER_EDGES
            && candidate.width_m >= MIN_WIDTH_M
        {
            sizes[candidate.region as usize] = FIELD_REGION;
            admitted += 1;
        }
    }
    let mut field_cells = 0u16;
    for index in 0..cells {
        if sizes[labels[index] as usize] == FIELD_REGION {
            flags[index] |= FIELD;
            field_cells += 1;
        }
    }
    FieldModelSummary {
        field_cells,
        admitted_regions: admitted,
        unexamined_regions: unexamined,
        field_value,
        ..FieldModelSummary::default()
    }
}
