//! The labelling and the boundary scan fed one row at a time: the pieces a
//! co-processor needs to find clusters without holding a label image.
//!
//! [`RowLabeller`] gives each row's survivors provisional labels from the
//! previous row only (runs touching runs above, diagonals included, joined
//! in a bounded union-find), and records, per column, where each run of a
//! cluster ends (the pixel below it is not a survivor). A cluster's lowest
//! pixel in a column, which the boundary scan turns into an obstacle point,
//! is the lowest of those ends. At the end of the frame [`RowLabeller::events`]
//! resolves the provisional labels: clusters are numbered as
//! [`super::clusters::label_clusters`] numbers them (1, 2, … in raster order
//! of their first pixel: a cluster's root is its smallest provisional label,
//! which its first run got), and each column's events come bottom to top, as
//! the whole-frame scan gives them (`(row, cluster)` of each cluster's lowest
//! pixel). A property test holds both to the whole-frame labelling and scan.
//!
//! Each run end carries a tag the caller computes when the end is recorded
//! ([`RowLabeller::push_with`]), while the rows below it are still at hand:
//! the row driver ([`crate::obstacle::drivers::rows`]) tags an end with its foot
//! walk.
//!
//! Memory: the union-find table, one row of labels, and per column at most
//! [`MAX_COLUMN_ENDS`] run ends (a column's ends of one cluster are merged
//! as they arrive).

use super::clusters::{find, union};
use crate::obstacle::ObstacleError;

/// Run ends one column holds by default (clusters it meets, after
/// merging); [`ColumnEnds`] takes another capacity where memory is short.
pub const MAX_COLUMN_ENDS: usize = 16;

/// Where a run of a cluster ends in a column.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct RunEnd {
    /// Provisional label of the run.
    pub label: u16,
    /// The run's last row.
    pub row: u16,
    /// The caller's tag ([`RowLabeller::push_with`]).
    pub tag: u16,
}

/// One column's run ends, at most `E`.
pub type ColumnEnds<const E: usize = MAX_COLUMN_ENDS> = heapless::Vec<RunEnd, E>;

/// One event of [`RowLabeller::events`]: a cluster's lowest pixel in a
/// column.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ColumnEvent {
    /// The pixel's row.
    pub row: u32,
    /// The cluster, numbered as [`super::clusters::label_clusters`] does.
    pub cluster: u16,
    /// The tag of its run end (0 for a run that ends in the last row).
    pub tag: u16,
}

/// Notes that a run of `label` ends at `row` of `column`; an earlier end of
/// the same cluster (as joined so far) gives way to it.
fn record_end<const E: usize>(
    parents: &[u16],
    ends: &mut ColumnEnds<E>,
    column: usize,
    end: RunEnd,
) -> Result<(), ObstacleError> {
    let root = find(parents, end.label);
    if let Some(earlier) = ends
        .iter_mut()
        .find(|earlier| find(parents, earlier.label) == root)
    {
        *earlier = end;
        return Ok(());
    }
    ends.push(end).map_err(|_| ObstacleError::TooManyEnds {
        column: column as u32,
        capacity: E as u32,
    })
}

/// Labels a frame row by row, each column holding up to `E` run ends; see
/// the module documentation.
pub struct RowLabeller<'a, const E: usize = MAX_COLUMN_ENDS> {
    parents: &'a mut [u16],
    above: &'a mut [u16],
    ends: &'a mut [ColumnEnds<E>],
    next: u16,
    row: u32,
}

impl<'a, const E: usize> RowLabeller<'a, E> {
    /// A labeller for rows of `above.len()` pixels: `parents` is the
    /// union-find table (its length bounds the provisional labels), `above`
    /// one row of labels, `ends` one entry per column.
    pub fn new(
        parents: &'a mut [u16],
        above: &'a mut [u16],
        ends: &'a mut [ColumnEnds<E>],
    ) -> Result<Self, ObstacleError> {
        if ends.len() < above.len() {
            return Err(ObstacleError::RowWidth);
        }
        above.fill(0);
        ends.iter_mut().for_each(|column| column.clear());
        if let Some(zero) = parents.get_mut(0) {
            *zero = 0;
        }
        Ok(Self {
            parents,
            above,
            ends,
            next: 1,
            row: 0,
        })
    }

    /// Labels the next row: `survivors` non-zero where a pixel survives;
    /// its provisional labels go to `out`. Run ends are tagged 0.
    pub fn push(&mut self, survivors: &[u16], out: &mut [u16]) -> Result<(), ObstacleError> {
        self.push_with(survivors, out, |_, _| Ok(0))
    }

    /// [`Self::push`], tagging each run end of the row above that this row
    /// closes with `tag(column, row)` (the end's pixel).
    pub fn push_with(
        &mut self,
        survivors: &[u16],
        out: &mut [u16],
        mut tag: impl FnMut(u32, u32) -> Result<u16, ObstacleError>,
    ) -> Result<(), ObstacleError> {
        let width = self.above.len();
        if survivors.len() != width || out.len() < width {
            return Err(ObstacleError::RowWidth);
        }
        let y = u16::try_from(self.row).map_err(|_| ObstacleError::TooManyRows)?;
        let capacity = self.parents.len().min(0x8000);
        let mut x = 0;
        while x < width {
            if survivors[x] == 0 {
                out[x] = 0;
                x += 1;
                continue;
            }
            let start = x;
            while x < width && survivors[x] != 0 {
                x += 1;
            }
            // The run start..x touches the row above from start − 1 to x.
            let touched = start.saturating_sub(1)..(x + 1).min(width);
            let mut label = 0u16;
            for &above in self.above.get(touched).unwrap_or_default() {
                if above != 0 {
                    label = match label {
                        0 => find(self.parents, above),
                        current => union(self.parents, current, above),
                    };
                }
            }
            if label == 0 {
                if self.next as usize >= capacity {
                    return Err(ObstacleError::TooManyClusters { capacity });
                }
                label = self.next;
                if let Some(slot) = self.parents.get_mut(label as usize) {
                    *slot = label;
                }
                self.next += 1;
            }
            out[start..x].fill(label);
        }
        // A run of the row above ends where this row's pixel is not set.
        if y > 0 {
            let pairs = self.above.iter().zip(out.iter()).zip(self.ends.iter_mut());
            for (column, ((&above, &now), ends)) in pairs.enumerate() {
                if above != 0 && now == 0 {
                    let row = y - 1;
                    let tag = tag(column as u32, row as u32)?;
                    let end = RunEnd {
                        label: above,
                        row,
                        tag,
                    };
                    record_end(self.parents, ends, column, end)?;
                }
            }
        }
        self.above.copy_from_slice(&out[..width]);
        self.row += 1;
        Ok(())
    }

    /// Ends the frame after the last row: the number of clusters, and in
    /// `events` for each column the lowest pixel of each cluster it meets,
    /// bottom to top (clusters numbered as `label_clusters` does).
    /// `numbers` is scratch as long as the union-find table.
    pub fn events(
        self,
        numbers: &mut [u16],
        mut events: impl FnMut(u32, &mut dyn Iterator<Item = ColumnEvent>),
    ) -> Result<u16, ObstacleError> {
        // The last row's runs end at the frame's bottom.
        if self.row > 0 {
            let last = (self.row - 1) as u16;
            let pairs = self.above.iter().zip(self.ends.iter_mut());
            for (column, (&label, ends)) in pairs.enumerate() {
                if label != 0 {
                    let end = RunEnd {
                        label,
                        row: last,
                        tag: 0,
                    };
                    record_end(self.parents, ends, column, end)?;
                }
            }
        }
        // Roots in increasing order are the clusters in raster order.
        let mut clusters = 0u16;
        for label in 1..self.next {
            if find(self.parents, label) == label {
                clusters += 1;
                if let Some(number) = numbers.get_mut(label as usize) {
                    *number = clusters;
                }
            }
        }
        let number = |label: u16| {
            numbers
                .get(find(self.parents, label) as usize)
                .copied()
                .unwrap_or(0)
        };
        for (column, ends) in self.ends.iter().take(self.above.len()).enumerate() {
            // Lowest end per cluster, bottom to top.
            let mut lowest: heapless::Vec<ColumnEvent, E> = heapless::Vec::new();
            for end in ends {
                let event = ColumnEvent {
                    row: end.row as u32,
                    cluster: number(end.label),
                    tag: end.tag,
                };
                match lowest.iter_mut().find(|e| e.cluster == event.cluster) {
                    Some(entry) if entry.row < event.row => *entry = event,
                    Some(_) => {}
                    None => {
                        // As many as `ends` holds: never full.
                        let _ = lowest.push(event);
                    }
                }
            }
            lowest.sort_unstable_by_key(|event| core::cmp::Reverse(event.row));
            events(column as u32, &mut lowest.iter().copied());
        }
        Ok(clusters)
    }

    /// The cluster number of a provisional label, once the frame is done
    /// (as [`Self::events`] numbers them), given its `numbers`.
    pub fn resolve(parents: &[u16], numbers: &[u16], label: u16) -> u16 {
        if label == 0 {
            return 0;
        }
        numbers
            .get(find(parents, label) as usize)
            .copied()
            .unwrap_or(0)
    }
}

#[cfg(test)]
mod tests {
    extern crate std;
    use std::vec;
    use std::vec::Vec;

    use super::super::clusters::label_clusters;
    use super::*;
    use crate::image::Image;

    /// Each column's `(row, label)` of every label's lowest pixel, bottom
    /// to top, by brute force over a labelled image.
    fn column_events(labels: &[u16], width: usize, height: usize, x: usize) -> Vec<(u32, u16)> {
        let mut events: Vec<(u32, u16)> = Vec::new();
        for y in (0..height).rev() {
            let label = labels[y * width + x];
            if label != 0 && events.iter().all(|&(_, met)| met != label) {
                events.push((y as u32, label));
            }
        }
        events
    }

    proptest::proptest! {
        #![proptest_config(proptest::prelude::ProptestConfig::with_cases(256))]

        /// Row by row, the same clusters with the same numbers as the
        /// whole-frame labelling, and the same events as its scan.
        #[test]
        fn rows_give_the_whole_frames_clusters_and_events(
            width in 1usize..40,
            height in 1usize..48,
            density in 0u32..1000,
            seed in proptest::collection::vec(0u32..1000, 40 * 48),
        ) {
            let survivors: Vec<u16> = seed[..width * height]
                .iter()
                .map(|&v| (v < density) as u16)
                .collect();
            let mut whole = survivors.clone();
            let mut parents = vec![0u16; 2048];
            let labelling = label_clusters(
                &mut Image::new(&mut whole[..], width as u32, height as u32).unwrap(),
                &mut parents,
            )
            .unwrap();

            let mut table = vec![0u16; 2048];
            let mut above = vec![0u16; width];
            let mut ends = vec![ColumnEnds::<MAX_COLUMN_ENDS>::new(); width];
            let mut labeller = RowLabeller::new(&mut table, &mut above, &mut ends).unwrap();
            let mut provisional = vec![0u16; width * height];
            for y in 0..height {
                let row = &survivors[y * width..(y + 1) * width];
                labeller.push(row, &mut provisional[y * width..(y + 1) * width]).unwrap();
            }
            let mut numbers = vec![0u16; 2048];
            let mut events = vec![Vec::new(); width];
            let clusters = match labeller.events(&mut numbers, |column, found| {
                events[column as usize] = found.map(|e| (e.row, e.cluster)).collect();
            }) {
                Ok(clusters) => clusters,
                // A column with more clusters than it holds: refused, not wrong.
                Err(ObstacleError::TooManyEnds { .. }) => return Ok(()),
                Err(error) => panic!("{error}"),
            };
            proptest::prop_assert_eq!(clusters, labelling.clusters);
            let resolved: Vec<u16> = provisional
                .iter()
                .map(|&label| RowLabeller::<MAX_COLUMN_ENDS>::resolve(&table, &numbers, label))
                .collect();
            proptest::prop_assert!(resolved == whole, "labels differ");
            for (x, found) in events.iter().enumerate() {
                proptest::prop_assert_eq!(found, &column_events(&whole, width, height, x));
            }
        }
    }

    #[test]
    fn a_u_joins_at_its_bottom_and_its_arms_end_in_each_column() {
        // Two arms that join in the last row: one cluster, its lowest pixel
        // in the arms' columns is in the bottom row.
        let rows: [&[u16]; 3] = [&[1, 0, 1], &[1, 0, 1], &[1, 1, 1]];
        let (mut table, mut above, mut ends) = (
            vec![0u16; 8],
            vec![0u16; 3],
            vec![ColumnEnds::<MAX_COLUMN_ENDS>::new(); 3],
        );
        let mut labeller = RowLabeller::new(&mut table, &mut above, &mut ends).unwrap();
        let mut out = [0u16; 3];
        for row in rows {
            labeller.push(row, &mut out).unwrap();
        }
        let mut events = Vec::new();
        let clusters = labeller
            .events(&mut [0u16; 8], |column, found| {
                events.push((
                    column,
                    found.map(|e| (e.row, e.cluster)).collect::<Vec<_>>(),
                ));
            })
            .unwrap();
        assert_eq!(clusters, 1);
        assert_eq!(
            events,
            vec![(0, vec![(2, 1)]), (1, vec![(2, 1)]), (2, vec![(2, 1)])]
        );
    }

    #[test]
    fn bad_rows_and_full_tables_are_errors() {
        let (mut table, mut above, mut ends) = (
            vec![0u16; 3],
            vec![0u16; 4],
            vec![ColumnEnds::<MAX_COLUMN_ENDS>::new(); 4],
        );
        let mut labeller = RowLabeller::new(&mut table, &mut above, &mut ends).unwrap();
        let mut out = [0u16; 4];
        assert_eq!(
            labeller.push(&[1, 0], &mut out),
            Err(ObstacleError::RowWidth)
        );
        // Labels 1 and 2 fit a table of 3 entries; a third run does not.
        assert!(matches!(
            labeller
                .push(&[1, 0, 1, 0], &mut out)
                .and_then(|()| labeller.push(&[0, 0, 0, 0], &mut out))
                .and_then(|()| labeller.push(&[1, 0, 0, 0], &mut out)),
            Err(ObstacleError::TooManyClusters { .. })
        ));
        let (mut table, mut above, mut ends) = (
            vec![0u16; 3],
            vec![0u16; 4],
            vec![ColumnEnds::<MAX_COLUMN_ENDS>::new(); 2],
        );
        assert!(RowLabeller::new(&mut table, &mut above, &mut ends).is_err());
    }
}
