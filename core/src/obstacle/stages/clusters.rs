//! Connected components (8-connected) of the surviving pixels, and the boundary
//! scan: for each cluster, its lowest pixel in each image column.
//!
//! Two-pass labelling with union-find over a bounded equivalence table:
//! provisional labels in a raster pass, resolved to their roots in a second.
//! A frame with more provisional labels than the table holds is an error
//! ([`ObstacleError::TooManyClusters`]), never a silent merge.

use crate::image::Image;
use crate::obstacle::ObstacleError;

/// The root of `label` in the union-find table `parents`.
pub(crate) fn find(parents: &[u16], mut label: u16) -> u16 {
    while let Some(&parent) = parents.get(label as usize) {
        if parent == label {
            break;
        }
        label = parent;
    }
    label
}

/// Joins the sets of `a` and `b`; the smaller root becomes the root.
pub(crate) fn union(parents: &mut [u16], a: u16, b: u16) -> u16 {
    let (ra, rb) = (find(parents, a), find(parents, b));
    let (low, high) = if ra < rb { (ra, rb) } else { (rb, ra) };
    if let Some(slot) = parents.get_mut(high as usize) {
        *slot = low;
    }
    low
}

/// What [`label_clusters`] found.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Labelling {
    /// Number of clusters.
    pub clusters: u16,
    /// The rows that hold any cluster pixel (empty when there are none):
    /// everything outside is background.
    pub rows: core::ops::Range<u32>,
}

/// Labels the set (non-zero) pixels of `labels` in place: 0 stays
/// background, clusters are numbered 1, 2, … in raster order of their first
/// pixel. `parents` is the equivalence table.
///
/// One raster pass over runs: each run of set pixels in a row takes the
/// label of the provisional labels it touches in the row above (its own
/// columns and one more on each side, so diagonals join), joining them when
/// they differ, or a new label; the run is filled with it. Runs of
/// background and of set pixels are found 32, then eight, pixels at a time.
/// The cluster numbers do not depend on the pass: a cluster's root is its
/// smallest provisional label, which its first pixel in raster order got.
///
/// ```
/// use pitchvision_core::Image;
/// use pitchvision_core::obstacle::stages::clusters::label_clusters;
///
/// // Diagonal neighbours join: (0, 0) and (1, 1) are one cluster.
/// let mut pixels = [1, 0, 0, 1, 0, 1, 0, 0, 0, 0, 0, 1];
/// let mut labels = Image::new(&mut pixels[..], 4, 3).unwrap();
/// let found = label_clusters(&mut labels, &mut [0; 8]).unwrap();
/// assert_eq!(found.clusters, 3);
/// assert_eq!(found.rows, 0..3);
/// assert_eq!(pixels, [1, 0, 0, 2, 0, 1, 0, 0, 0, 0, 0, 3]);
/// ```
pub fn label_clusters<C>(
    labels: &mut Image<C, u16>,
    parents: &mut [u16],
) -> Result<Labelling, ObstacleError>
where
    C: AsRef<[u16]> + AsMut<[u16]>,
{
    // Labels stay below the renumbering mark (0x8000).
    let capacity = parents.len().min(0x8000);
    let mut next: u16 = 1;
    if let Some(zero) = parents.get_mut(0) {
        *zero = 0;
    }
    let (w, h) = (labels.width() as usize, labels.height() as usize);
    let stride = labels.stride();
    let data = labels.as_mut_slice();
    let (mut first_row, mut end_row) = (h, 0);
    for y in 0..h {
        let (done, rest) = data.split_at_mut(y * stride);
        let Some(row) = rest.get_mut(..w) else {
            break;
        };
        let above = match y.checked_sub(1) {
            Some(previous) => done.get(previous * stride..previous * stride + w),
            None => None,
        };
        let mut x = next_set(row, 0);
        if x < w {
            first_row = first_row.min(y);
            end_row = y + 1;
        }
        while x < w {
            // One run of set pixels, x..end; it touches the above row's
            // labels from x - 1 to end (diagonals included).
            let end = next_clear(row, x);
            let mut label = 0;
            if let Some(touching) =
                above.and_then(|above| above.get(x.saturating_sub(1)..(end + 1).min(w)))
            {
                let mut previous = 0;
                for &neighbour in touching {
                    if neighbour != 0 && neighbour != previous {
                        label = if label == 0 {
                            neighbour
                        } else {
                            union(parents, label, neighbour)
                        };
                    }
                    previous = neighbour;
                }
            }
            if label == 0 {
                if next as usize >= capacity {
                    return Err(ObstacleError::TooManyClusters { capacity });
                }
                parents[next as usize] = next;
                label = next;
                next += 1;
            }
            if let Some(run) = row.get_mut(x..end) {
                run.fill(label);
            }
            x = next_set(row, end);
        }
    }
    // Roots to consecutive cluster numbers, reusing the table: a root's
    // entry becomes its number (marked by the high bit during the pass).
    let mut clusters: u16 = 0;
    const NUMBERED: u16 = 0x8000;
    for label in 1..next {
        let root = find_numbered(parents, label);
        if root == label {
            clusters += 1;
            parents[label as usize] = clusters | NUMBERED;
        }
    }
    for y in first_row..end_row {
        let Some(row) = data.get_mut(y * stride..y * stride + w) else {
            break;
        };
        // The first pass gave every run one provisional label.
        let (mut last, mut number) = (0u16, 0u16);
        let mut x = next_set(row, 0);
        while x < w {
            let end = next_clear(row, x);
            if row[x] != last {
                last = row[x];
                let root = find_numbered(parents, last);
                number = parents.get(root as usize).map_or(0, |n| n & !NUMBERED);
            }
            if let Some(run) = row.get_mut(x..end) {
                run.fill(number);
            }
            x = next_set(row, end);
        }
    }
    let rows = if first_row < end_row {
        first_row as u32..end_row as u32
    } else {
        0..0
    };
    Ok(Labelling { clusters, rows })
}

/// The first non-zero entry of `row` at or after `from`, or `row.len()`.
fn next_set(row: &[u16], from: usize) -> usize {
    next_where::<true>(row, from)
}

/// The first zero entry of `row` at or after `from`, or `row.len()`.
fn next_clear(row: &[u16], from: usize) -> usize {
    next_where::<false>(row, from)
}

/// The first entry at or after `from` that is non-zero (`SET`) or zero, or
/// `row.len()`: 32, then eight entries at a time while none is.
#[inline(always)]
fn next_where<const SET: bool>(row: &[u16], from: usize) -> usize {
    let hit = |v: u16| (v != 0) == SET;
    let any_hit = |chunk: &[u16]| chunk.iter().fold(false, |any, &v| any | hit(v));
    let mut x = from;
    for step in [32, 8] {
        while let Some(chunk) = row.get(x..x + step) {
            if any_hit(chunk) {
                break;
            }
            x += step;
        }
    }
    while x < row.len() && !hit(row[x]) {
        x += 1;
    }
    x.min(row.len())
}

/// `find` that stops at entries already renumbered (high bit set).
fn find_numbered(parents: &[u16], mut label: u16) -> u16 {
    while let Some(&parent) = parents.get(label as usize) {
        if parent == label || parent & 0x8000 != 0 {
            break;
        }
        label = parent;
    }
    label
}

#[cfg(test)]
mod tests {
    use std::vec;

    use super::*;
    use crate::obstacle::test_masks::parse;

    fn label(mask: &str) -> (u16, std::vec::Vec<u16>, u32) {
        let (width, height, data) = parse(mask);
        let mut labels: std::vec::Vec<u16> = data.iter().map(|&v| v as u16).collect();
        let mut parents = [0u16; 64];
        let found = label_clusters(
            &mut Image::new(&mut labels[..], width, height).unwrap(),
            &mut parents,
        )
        .unwrap();
        (found.clusters, labels, width)
    }

    #[test]
    fn eight_connectivity_joins_diagonals() {
        let (count, labels, width) = label(
            "
            #...#
            .#.#.
            ..#..
            .....
            ##..#",
        );
        assert_eq!(count, 3);
        let at = |x: u32, y: u32| labels[(y * width + x) as usize];
        assert_eq!(at(0, 0), at(4, 0));
        assert_eq!(at(0, 0), at(2, 2));
        assert_ne!(at(0, 4), at(4, 4));
        assert_eq!(at(0, 4), at(1, 4));
    }

    #[test]
    fn u_shape_merges_into_one_cluster() {
        let (count, labels, _) = label(
            "
            #...#...#
            #...#...#
            #####...#
            #.......#
            #########",
        );
        assert_eq!(count, 1);
        assert!(labels.iter().all(|l| *l <= 1));
    }

    #[test]
    fn too_many_labels_is_an_error() {
        let (width, height, data) = parse(
            "
            #.#.#.#.#",
        );
        let mut labels: std::vec::Vec<u16> = data.iter().map(|&v| v as u16).collect();
        let mut parents = [0u16; 4];
        assert_eq!(
            label_clusters(
                &mut Image::new(&mut labels[..], width, height).unwrap(),
                &mut parents
            ),
            Err(ObstacleError::TooManyClusters { capacity: 4 })
        );
    }

    /// Flood fill from each unlabelled set pixel in raster order: the
    /// numbering the labelling promises.
    fn flood_fill(width: usize, height: usize, set: &[bool]) -> std::vec::Vec<u16> {
        let mut labels = vec![0u16; set.len()];
        let mut next = 0;
        for start in 0..set.len() {
            if !set[start] || labels[start] != 0 {
                continue;
            }
            next += 1;
            labels[start] = next;
            let mut stack = vec![start];
            while let Some(index) = stack.pop() {
                let (x, y) = ((index % width) as i64, (index / width) as i64);
                for (dx, dy) in (-1..=1).flat_map(|dy| (-1..=1).map(move |dx| (dx, dy))) {
                    let (nx, ny) = (x + dx, y + dy);
                    if nx < 0 || ny < 0 || nx >= width as i64 || ny >= height as i64 {
                        continue;
                    }
                    let neighbour = ny as usize * width + nx as usize;
                    if set[neighbour] && labels[neighbour] == 0 {
                        labels[neighbour] = next;
                        stack.push(neighbour);
                    }
                }
            }
        }
        labels
    }

    proptest::proptest! {
        #[test]
        fn labels_equal_a_flood_fill(
            width in 1usize..40,
            height in 1usize..30,
            density in 1u32..9,
            seed in proptest::collection::vec(0u32..10, 40 * 30),
        ) {
            let set: std::vec::Vec<bool> =
                seed[..width * height].iter().map(|&v| v < density).collect();
            let mut labels: std::vec::Vec<u16> = set.iter().map(|&v| v as u16).collect();
            let mut parents = [0u16; 1024];
            let image = &mut Image::new(&mut labels[..], width as u32, height as u32).unwrap();
            let found = label_clusters(image, &mut parents).unwrap();
            let expected = flood_fill(width, height, &set);
            proptest::prop_assert_eq!(&labels, &expected);
            proptest::prop_assert_eq!(found.clusters, expected.iter().copied().max().unwrap_or(0));
            let rows: std::vec::Vec<usize> =
                (0..height).filter(|y| set[y * width..(y + 1) * width].contains(&true)).collect();
            let expected_rows = match (rows.first(), rows.last()) {
                (Some(&first), Some(&last)) => first as u32..last as u32 + 1,
                _ => 0..0,
            };
            proptest::prop_assert_eq!(found.rows, expected_rows);
        }
    }
}
