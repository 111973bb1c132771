//! Connected components (8-connected) of the surviving pixels, and the boundary
//! scan: for each cluster, its lowest pixel in each image column.
//!
//! Two-pass labelling with union-find over a bounded equivalence table:
//! provisional labels in a raster pass, resolved to their roots in a second.
//! A frame with more provisional labels than the table holds is an error
//! ([`ClusterError::TooManyLabels`]), never a silent merge.

use crate::image::Image;

/// Why labelling failed.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ClusterError {
    /// More provisional labels than the equivalence table holds.
    TooManyLabels {
        /// Entries of the table.
        capacity: usize,
    },
}

fn find(parents: &[u16], mut label: u16) -> u16 {
    while let Some(&parent) = parents.get(label as usize) {
        if parent == label {
            break;
        }
        label = parent;
    }
    label
}

fn union(parents: &mut [u16], a: u16, b: u16) -> u16 {
    let (ra, rb) = (find(parents, a), find(parents, b));
    let (low, high) = if ra < rb { (ra, rb) } else { (rb, ra) };
    if let Some(slot) = parents.get_mut(high as usize) {
        *slot = low;
    }
    low
}

/// Labels the pixels where `survives(value, x, y)` holds, in place in
/// `labels` (0 = background, clusters numbered 1, 2, … in raster order of
/// their first pixel). `value` is what `labels` held at `(x, y)` before (the
/// detector keeps its line-width map there). `parents` is the equivalence
/// table; returns the number of clusters.
pub fn label_clusters<C>(
    labels: &mut Image<C, u16>,
    parents: &mut [u16],
    mut survives: impl FnMut(u16, u32, u32) -> bool,
) -> Result<u16, ClusterError>
where
    C: AsRef<[u16]> + AsMut<[u16]>,
{
    // Labels stay below the renumbering mark (0x8000).
    let capacity = parents.len().min(0x8000);
    let (width, height) = (labels.width(), labels.height());
    let mut next: u16 = 1;
    if let Some(zero) = parents.get_mut(0) {
        *zero = 0;
    }
    let stride = labels.stride();
    let (w, h) = (width as usize, height as usize);
    let data = labels.as_mut_slice();
    for y in 0..h {
        for x in 0..w {
            let index = y * stride + x;
            let previous = data[index];
            if !survives(previous, x as u32, y as u32) {
                data[index] = 0;
                continue;
            }
            // Causal 8-neighbours: W, NW, N, NE.
            let west = if x > 0 { data[index - 1] } else { 0 };
            let (north_west, north, north_east) = if y > 0 {
                let above = index - stride;
                (
                    if x > 0 { data[above - 1] } else { 0 },
                    data[above],
                    if x + 1 < w { data[above + 1] } else { 0 },
                )
            } else {
                (0, 0, 0)
            };
            let mut label = 0u16;
            for neighbour in [west, north_west, north, north_east] {
                if neighbour != 0 && neighbour != label {
                    label = if label == 0 {
                        neighbour
                    } else {
                        union(parents, label, neighbour)
                    };
                }
            }
            if label == 0 {
                if next as usize >= capacity {
                    return Err(ClusterError::TooManyLabels { capacity });
                }
                parents[next as usize] = next;
                label = next;
                next += 1;
            }
            data[index] = label;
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
    for y in 0..height {
        for pixel in labels.row_mut(y).iter_mut() {
            if *pixel != 0 {
                let root = find_numbered(parents, *pixel);
                *pixel = parents.get(root as usize).map_or(0, |n| n & !NUMBERED);
            }
        }
    }
    Ok(clusters)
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
        let mut labels = vec![0u16; data.len()];
        let mut parents = [0u16; 64];
        let count = label_clusters(
            &mut Image::new(&mut labels[..], width, height).unwrap(),
            &mut parents,
            |_, x, y| data[(y * width + x) as usize] != 0,
        )
        .unwrap();
        (count, labels, width)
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
        let mut labels = vec![0u16; data.len()];
        let mut parents = [0u16; 4];
        assert_eq!(
            label_clusters(
                &mut Image::new(&mut labels[..], width, height).unwrap(),
                &mut parents,
                |_, x, y| data[(y * width + x) as usize] != 0,
            ),
            Err(ClusterError::TooManyLabels { capacity: 4 })
        );
    }
}
