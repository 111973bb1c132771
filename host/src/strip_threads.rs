//! The obstacle detector's strips on threads ([`TimedThreads`]), and the
//! shares of the band's rows that balance the next frame's strips by how
//! long each strip took ([`StripBalance`]).
//!
//! The strips of a frame do not cost the same a row: the upper one holds
//! the horizon (refined cells of the line-width map) and the wall beyond
//! the field (non-green rows, every pixel through the distance transform),
//! and the lower one mostly green carpet, which every stage skips. Equal
//! strips leave one thread waiting for the other; the shares give each
//! strip rows in proportion to the rows a second it managed on the last
//! frame. Any shares give the same result (the core's property tests), so
//! the balance changes only the time.

use std::time::{Duration, Instant};

use pitchvision_core::obstacle::drivers::strips::{StripJob, StripRunner, StripTask};
use pitchvision_core::obstacle::ObstacleError;

/// Runs the strips on scoped threads, the first on the calling thread, and
/// keeps how many rows each strip had and how long it took.
#[derive(Default)]
pub struct TimedThreads {
    /// Rows and time of each strip of the last run, in order.
    pub times: Vec<(u32, Duration)>,
}

impl StripRunner for TimedThreads {
    fn run(
        &mut self,
        tasks: &mut [StripTask<'_, '_>],
        job: &StripJob<'_>,
    ) -> Result<(), ObstacleError> {
        self.times.clear();
        let Some((first, rest)) = tasks.split_first_mut() else {
            return Ok(());
        };
        let timed = |task: &mut StripTask<'_, '_>| {
            let start = Instant::now();
            let result = job(task);
            let rows = task.rows();
            (result, (rows.end - rows.start, start.elapsed()))
        };
        let outcomes = std::thread::scope(|scope| {
            let handles: Vec<_> = rest
                .iter_mut()
                .map(|task| scope.spawn(move || timed(task)))
                .collect();
            let mut outcomes = vec![timed(first)];
            for handle in handles {
                // The core does not panic; a panic is a bug, passed on.
                outcomes.push(
                    handle
                        .join()
                        .unwrap_or_else(|panic| std::panic::resume_unwind(panic)),
                );
            }
            outcomes
        });
        let mut result = Ok(());
        for (outcome, time) in outcomes {
            result = result.and(outcome);
            self.times.push(time);
        }
        result
    }
}

/// Units of a share: the shares of `n` strips add up to `n ·` this.
pub const SHARE_UNIT: u32 = 1 << 16;

/// Each strip's share of the band's rows for the next frame
/// ([`pitchvision_core::obstacle::Strips::shares`]).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct StripBalance {
    shares: Vec<u32>,
}

impl StripBalance {
    /// Equal shares for `strips` strips.
    pub fn new(strips: usize) -> Self {
        Self {
            shares: vec![SHARE_UNIT; strips],
        }
    }

    /// The shares.
    pub fn shares(&self) -> &[u32] {
        &self.shares
    }

    /// Moves the shares a quarter of the way towards those that would have
    /// made every strip of the last frame take the same time: strip `k`'s
    /// rows in proportion to its rows a second. Each share stays within
    /// half and twice the equal share, so that a strip of `n` gets at most
    /// `4n / (n + 3)` times the equal strip's rows, under four
    /// ([`most_strip_rows`]). A run that does not match the shares (another
    /// strip count, a strip without rows or time) leaves them as they are.
    pub fn update(&mut self, times: &[(u32, Duration)]) {
        if times.len() != self.shares.len()
            || times
                .iter()
                .any(|&(rows, time)| rows == 0 || time.is_zero())
        {
            return;
        }
        let speeds: Vec<f64> = times
            .iter()
            .map(|&(rows, time)| rows as f64 / time.as_secs_f64())
            .collect();
        let total: f64 = speeds.iter().sum();
        let strips = self.shares.len() as f64;
        let unit = SHARE_UNIT as f64;
        for (share, speed) in self.shares.iter_mut().zip(&speeds) {
            let target = speed / total * strips * unit;
            let moved = *share as f64 + (target - *share as f64) / 4.0;
            *share = moved.clamp(unit / 2.0, 2.0 * unit) as u32;
        }
    }
}

/// The most rows a strip of `strips` over `rows` rows can get from a
/// [`StripBalance`]'s shares: four equal strips' rows, and one for
/// rounding (at most the rows).
pub fn most_strip_rows(rows: u32, strips: usize) -> u32 {
    rows.div_ceil(strips.max(1) as u32)
        .saturating_mul(4)
        .saturating_add(1)
        .min(rows)
}

#[cfg(test)]
mod tests {
    use super::*;
    use pitchvision_core::obstacle::drivers::strips::strip_rows;

    #[test]
    fn the_slow_strip_gets_fewer_rows_until_both_take_the_same_time() {
        // A strip whose rows cost three times the other's: a time a row of
        // 3 and 1. Balanced, it holds a quarter of the rows.
        let mut balance = StripBalance::new(2);
        let cost = [3.0, 1.0];
        for _ in 0..40 {
            let rows: Vec<u32> = (0..2)
                .map(|k| {
                    let range = strip_rows(0..1000, 2, k, Some(balance.shares()));
                    range.end - range.start
                })
                .collect();
            let times: Vec<(u32, Duration)> = rows
                .iter()
                .zip(cost)
                .map(|(&rows, cost)| (rows, Duration::from_secs_f64(rows as f64 * cost * 1e-6)))
                .collect();
            balance.update(&times);
        }
        let first = strip_rows(0..1000, 2, 0, Some(balance.shares()));
        assert!((240..=260).contains(&first.end), "{first:?}");
        // Bounded: never beyond twice the equal share, so the scratch of
        // `most_strip_rows` holds every strip.
        let mut lopsided = StripBalance::new(2);
        for _ in 0..100 {
            lopsided.update(&[
                (500, Duration::from_secs(100)),
                (500, Duration::from_millis(1)),
            ]);
        }
        let [slow, fast] = [lopsided.shares()[0], lopsided.shares()[1]];
        assert!(slow == SHARE_UNIT / 2 && (2 * SHARE_UNIT - 64..=2 * SHARE_UNIT).contains(&fast));
        let second = strip_rows(0..1000, 2, 1, Some(lopsided.shares()));
        assert!(second.end - second.start <= most_strip_rows(1000, 2));
        // A run of another shape changes nothing.
        let before = lopsided.clone();
        lopsided.update(&[(500, Duration::from_millis(1))]);
        lopsided.update(&[(0, Duration::from_millis(1)), (500, Duration::ZERO)]);
        assert_eq!(lopsided, before);
    }
}
