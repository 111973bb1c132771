//! The field's colour estimated from the frame, for venues where fixed
//! green thresholds fail (a green colour cast calls white robots carpet,
//! sunlight calls carpet an obstacle).
//!
//! The estimate stays in OpenCV's 8-bit HSV, the colour space of the fixed
//! thresholds, so its result is a [`GreenThresholds`] and the paper's stages
//! run unchanged on one binary mask. Hue is the one axis a colour cast or a
//! change of brightness moves least, so the carpet is found as the peak of a
//! hue histogram; saturation and value bounds are then set *relative to the
//! carpet's own*, which is what makes white (lines, most robots) "bright and
//! unsaturated for this field" rather than against absolute numbers.
//!
//! Anchors: HULKs' `FieldColorDetection` and the Nao Devils'
//! `ChromaticityFieldColorDetection` decide field colour on chromaticity,
//! independent of lightness, with thresholds configured per venue. This
//! module keeps the lightness-independent decision (hue) but sets the
//! thresholds from each frame's dominant hue below the horizon, and keeps
//! the configured ones when a frame shows none.
//!
//! Algorithm, on a sparse sample (about [`SAMPLE_COLUMNS`] columns, rows the
//! same distance apart) of the rows from `first_row` down, which the caller
//! takes from the scale grid (the first row that can see the ground):
//! 1. candidates are samples with S ≥ [`S_FLOOR`] and V ≥ [`V_FLOOR`] (greys
//!    and black have no meaningful hue);
//! 2. their hue histogram, smoothed over ±2 bins, has its peak (ties to the
//!    bin with more samples) searched
//!    within [`HUE_BOUNDS`] (yellow-green to cyan: no venue carpet is red or
//!    blue);
//! 3. the candidates within ±[`PEAK_REACH`] of the peak are the carpet; if
//!    they are fewer than [`MIN_SUPPORT_PERMILLE`] of all samples (a robot's
//!    body fills the frame, or no field is in view), the estimate falls back
//!    to the configured thresholds and says why;
//! 4. from the carpet's quantiles (histograms, no sorting, no heap): hue
//!    window `peak ± (spread of its 2 %–98 % quantiles + 2)`, clamped to
//!    6..=20; S ≥ max(40, 0.9 · its 10 % quantile); V from 0.3 · its median
//!    to 1.2 · its 99 % quantile + 10.
//!
//! The constants were set on the eight HULKs frames in `fixtures/real/`
//! (`tests/it/real_frames.rs` measures every one) and are few and round on
//! purpose: eight frames do not support more.

use super::colour::{rgb_to_hsv, GreenThresholds, Hsv};
use crate::image::{ChannelOrder, Image};

/// Samples per row of the estimate (the column step, and the row step, is
/// `width / 64`, [`sample_step`]).
pub const SAMPLE_COLUMNS: u32 = 64;
/// Lowest saturation of a candidate carpet sample.
pub const S_FLOOR: u8 = 40;
/// Lowest value of a candidate carpet sample.
pub const V_FLOOR: u8 = 15;
/// The hues a carpet may have, OpenCV units (degrees / 2).
pub const HUE_BOUNDS: (u8, u8) = (30, 100);
/// Hue distance from the peak within which a candidate counts as carpet.
pub const PEAK_REACH: u8 = 10;
/// Least share of the samples the carpet must hold, per mille.
pub const MIN_SUPPORT_PERMILLE: u32 = 250;

/// Where the thresholds of the green filter came from.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum GreenSource {
    /// The configured thresholds (`mode = "fixed"`).
    Fixed,
    /// Estimated from the frame: the carpet's hue and its share of the
    /// samples.
    Estimated {
        /// Peak hue, OpenCV units.
        peak_hue: u8,
        /// The carpet's share of the samples, per mille.
        support_permille: u16,
    },
    /// This frame's estimate was refused; the smoothed estimate of earlier
    /// frames was kept ([`FieldColourTracker`]).
    Held {
        /// Frames since the last accepted estimate.
        frames: u16,
    },
    /// The estimate was refused; the configured thresholds were used.
    Fallback(Fallback),
}

/// Why an estimate fell back to the configured thresholds.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum Fallback {
    /// No sampled row can see the ground.
    NoGround,
    /// No hue within [`HUE_BOUNDS`] holds [`MIN_SUPPORT_PERMILLE`] of the
    /// samples (a body fills the frame, or no field is in view).
    NoFieldColour {
        /// The best candidate's share, per mille.
        support_permille: u16,
    },
}

/// The thresholds the green filter used, and where they came from.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct FieldColour {
    /// The thresholds.
    pub thresholds: GreenThresholds,
    /// Their origin.
    pub source: GreenSource,
}

impl FieldColour {
    /// The configured thresholds, unestimated.
    pub const fn fixed(thresholds: GreenThresholds) -> Self {
        Self {
            thresholds,
            source: GreenSource::Fixed,
        }
    }
}

/// Frames a [`FieldColourTracker`] keeps its estimate through refused ones.
pub const HOLD_FRAMES: u16 = 30;

/// The most a bound of an estimate may move from the smoothed one and
/// still be smoothed; beyond it a [`FieldColourTracker`] takes the new
/// estimate as it is (the light changed, or a replay jumped).
pub const JUMP: u16 = 16;

/// Smooths the estimate over a stream of frames: each accepted estimate
/// moves the thresholds a quarter of the way to it (an exponential average
/// in 1/16 units, so a single odd frame shifts them little) unless a bound
/// jumps by more than [`JUMP`], where it takes the estimate; and a refused
/// one keeps the average for up to [`HOLD_FRAMES`] frames before the
/// configured thresholds take over. A few bytes of state, no heap; a convex
/// combination of ordered bounds stays ordered.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct FieldColourTracker {
    /// `h_min h_max s_min s_max v_min v_max`, 1/16 units.
    smoothed: Option<[u16; 6]>,
    frames_since_estimate: u16,
}

impl FieldColourTracker {
    /// A tracker that has seen no frame.
    pub const fn new() -> Self {
        Self {
            smoothed: None,
            frames_since_estimate: 0,
        }
    }

    /// The thresholds for this frame from its own `estimate`.
    pub fn update(&mut self, estimate: FieldColour) -> FieldColour {
        let thresholds = |b: [u16; 6]| GreenThresholds::from_array(b.map(|v| ((v + 8) >> 4) as u8));
        match estimate.source {
            GreenSource::Estimated { .. } => {
                let new = estimate.thresholds.to_array().map(|v| (v as u16) << 4);
                let smoothed = match self.smoothed {
                    // A new light (a bound moved by more than JUMP): start
                    // from it rather than drift towards it.
                    Some(old)
                        if old
                            .iter()
                            .zip(new)
                            .all(|(&o, n)| o.abs_diff(n) <= JUMP << 4) =>
                    {
                        core::array::from_fn(|i| ((3 * old[i] as u32 + new[i] as u32) / 4) as u16)
                    }
                    _ => new,
                };
                self.smoothed = Some(smoothed);
                self.frames_since_estimate = 0;
                FieldColour {
                    thresholds: thresholds(smoothed),
                    source: estimate.source,
                }
            }
            GreenSource::Fallback(_) => {
                self.frames_since_estimate = self.frames_since_estimate.saturating_add(1);
                match self.smoothed {
                    Some(smoothed) if self.frames_since_estimate <= HOLD_FRAMES => FieldColour {
                        thresholds: thresholds(smoothed),
                        source: GreenSource::Held {
                            frames: self.frames_since_estimate,
                        },
                    },
                    _ => {
                        self.smoothed = None;
                        estimate
                    }
                }
            }
            GreenSource::Fixed | GreenSource::Held { .. } => estimate,
        }
    }
}

/// A histogram over `u8` values with quantiles.
struct Histogram<const BINS: usize> {
    counts: [u32; BINS],
    total: u32,
}

impl<const BINS: usize> Histogram<BINS> {
    const fn new() -> Self {
        Self {
            counts: [0; BINS],
            total: 0,
        }
    }

    fn add(&mut self, value: u8) {
        if let Some(count) = self.counts.get_mut(value as usize) {
            *count += 1;
            self.total += 1;
        }
    }

    /// The smallest value with more than `total · permille / 1000` samples
    /// at or below it (the `⌊p·n⌋`-th smallest sample, counting from 0).
    fn quantile(&self, permille: u32) -> u8 {
        let rank = (self.total as u64 * permille as u64 / 1000) as u32;
        let mut seen = 0u32;
        for (value, &count) in self.counts.iter().enumerate() {
            seen += count;
            if seen > rank {
                return value as u8;
            }
        }
        (BINS - 1) as u8
    }
}

/// Estimates the field's green thresholds from `frame`'s rows from
/// `first_row` down; `configured` are used, and the result says so, when the
/// frame shows no field colour. Reads about 64 × 48 pixels at any size,
/// allocates nothing.
///
/// ```
/// use pitchvision_core::obstacle::stages::field_colour::{estimate, GreenSource};
/// use pitchvision_core::obstacle::stages::colour::GreenThresholds;
/// use pitchvision_core::{ChannelOrder, Image};
/// // A carpet under a strong green-yellow cast: hue 40 (OpenCV units).
/// let frame: Vec<u8> = [120u8, 160, 40].repeat(64 * 48);
/// let image = Image::with_layout(&frame[..], 64, 48, 3, 64 * 3).unwrap();
/// let found = estimate(&image, ChannelOrder::Rgb, 0, &GreenThresholds::default());
/// assert!(matches!(found.source, GreenSource::Estimated { peak_hue: 40, .. }));
/// // A grey frame: no field colour, the configured thresholds.
/// let grey = [128u8; 64 * 48 * 3];
/// let image = Image::with_layout(&grey[..], 64, 48, 3, 64 * 3).unwrap();
/// let found = estimate(&image, ChannelOrder::Rgb, 0, &GreenThresholds::default());
/// assert_eq!(found.thresholds, GreenThresholds::default());
/// ```
pub fn estimate<C: AsRef<[u8]>>(
    frame: &Image<C, u8>,
    order: ChannelOrder,
    first_row: u32,
    configured: &GreenThresholds,
) -> FieldColour {
    if frame.channels() != 3 || first_row >= frame.height() {
        return FieldColour {
            thresholds: *configured,
            source: GreenSource::Fallback(Fallback::NoGround),
        };
    }
    let step = sample_step(frame.width()) as usize;
    estimate_from_samples(
        |visit: &mut dyn FnMut(Hsv)| {
            let mut y = first_row;
            while y < frame.height() {
                let row = frame.row(y);
                let mut x = 0;
                while let Some(pixel) = row.get(3 * x..3 * x + 3) {
                    let (r, g, b) = order.split(pixel);
                    visit(rgb_to_hsv(r, g, b));
                    x += step;
                }
                y += step as u32;
            }
        },
        configured,
    )
}

/// The distance between samples of [`estimate`], in columns and in rows:
/// `width / SAMPLE_COLUMNS`, at least 1.
pub const fn sample_step(width: u32) -> u32 {
    let step = width / SAMPLE_COLUMNS;
    if step == 0 {
        1
    } else {
        step
    }
}

/// [`estimate`] on the samples `for_each_sample` visits (each call visits
/// them all, in the same order); `configured` where they show no field
/// colour ([`Fallback::NoGround`] where there are none). The field model
/// calls it with its own sample grid.
pub fn estimate_from_samples(
    for_each_sample: impl Fn(&mut dyn FnMut(Hsv)),
    configured: &GreenThresholds,
) -> FieldColour {
    let fallback = |reason| FieldColour {
        thresholds: *configured,
        source: GreenSource::Fallback(reason),
    };
    // 1–2. The hue histogram of the candidates, and its smoothed peak.
    let mut hues = Histogram::<181>::new();
    let mut sampled = 0u32;
    for_each_sample(&mut |hsv| {
        sampled += 1;
        if hsv.s >= S_FLOOR && hsv.v >= V_FLOOR {
            hues.add(hsv.h);
        }
    });
    if sampled == 0 {
        return fallback(Fallback::NoGround);
    }
    let smoothed = |h: usize| -> u32 {
        hues.counts[h.saturating_sub(2)..(h + 3).min(181)]
            .iter()
            .sum()
    };
    let (low, high) = (HUE_BOUNDS.0 as usize, HUE_BOUNDS.1 as usize);
    let mut peak = low;
    // Ties of the smoothed count go to the bin with more samples itself.
    let rank = |h: usize| (smoothed(h), hues.counts[h]);
    for h in low..=high {
        if rank(h) > rank(peak) {
            peak = h;
        }
    }
    let peak = peak as u8;
    // 3. The carpet: candidates near the peak, and its share.
    let near = |h: u8| h.abs_diff(peak) <= PEAK_REACH;
    let (mut carpet_hue, mut carpet_s, mut carpet_v) = (
        Histogram::<181>::new(),
        Histogram::<256>::new(),
        Histogram::<256>::new(),
    );
    for_each_sample(&mut |hsv| {
        if hsv.s >= S_FLOOR && hsv.v >= V_FLOOR && near(hsv.h) {
            carpet_hue.add(hsv.h);
            carpet_s.add(hsv.s);
            carpet_v.add(hsv.v);
        }
    });
    let support_permille = (carpet_hue.total as u64 * 1000 / sampled.max(1) as u64) as u16;
    if (support_permille as u32) < MIN_SUPPORT_PERMILLE {
        return fallback(Fallback::NoFieldColour { support_permille });
    }
    // 4. Bounds relative to the carpet.
    let spread = peak
        .abs_diff(carpet_hue.quantile(20))
        .max(carpet_hue.quantile(980).abs_diff(peak));
    let half_width = (spread + 2).clamp(6, 20);
    let s_min = (9 * carpet_s.quantile(100) as u32 / 10).max(S_FLOOR as u32);
    let v_min = (3 * carpet_v.quantile(500) as u32 / 10).max(5);
    let v_max = (6 * carpet_v.quantile(990) as u32 / 5 + 10).min(255);
    FieldColour {
        thresholds: GreenThresholds {
            h_min: peak.saturating_sub(half_width),
            h_max: (peak + half_width).min(180),
            s_min: s_min as u8,
            s_max: 255,
            v_min: v_min as u8,
            v_max: v_max as u8,
        },
        source: GreenSource::Estimated {
            peak_hue: peak,
            support_permille,
        },
    }
}

#[cfg(test)]
mod tests {
    use std::vec::Vec;

    use super::*;

    /// A frame of `carpet` with a `block` colour over the given share of
    /// rows, plus deterministic noise of ±`noise` per channel.
    fn frame(carpet: [u8; 3], block: [u8; 3], block_rows: u32, noise: i32) -> Vec<u8> {
        let (width, height) = (160u32, 120u32);
        let mut state = 12345u32;
        let mut data = Vec::new();
        for y in 0..height {
            for _ in 0..width {
                let colour = if y < block_rows { block } else { carpet };
                for c in colour {
                    state = state.wrapping_mul(1_103_515_245).wrapping_add(12_345);
                    let jitter = ((state >> 16) % (2 * noise as u32 + 1)) as i32 - noise;
                    data.push((c as i32 + jitter).clamp(0, 255) as u8);
                }
            }
        }
        data
    }

    fn run(data: &[u8]) -> FieldColour {
        let image = Image::with_layout(data, 160, 120, 3, 480).unwrap();
        estimate(&image, ChannelOrder::Rgb, 0, &GreenThresholds::default())
    }

    #[test]
    fn a_frame_filled_by_a_robot_falls_back() {
        // White-grey plastic with a small strip of carpet at the bottom.
        let found = run(&frame([40, 140, 50], [200, 205, 200], 110, 4));
        assert!(matches!(
            found.source,
            GreenSource::Fallback(Fallback::NoFieldColour { .. })
        ));
        assert_eq!(found.thresholds, GreenThresholds::default());
        // No row to sample.
        let image = Image::with_layout(&[0u8; 480][..], 160, 1, 3, 480).unwrap();
        let found = estimate(&image, ChannelOrder::Rgb, 1, &GreenThresholds::default());
        assert_eq!(found.source, GreenSource::Fallback(Fallback::NoGround));
    }

    #[test]
    fn a_colour_cast_moves_the_estimate_not_the_decision() {
        // The same carpet and white robot, neutral and under a green cast
        // (red and blue scaled down): the fixed thresholds call the cast
        // robot green, the estimate does not, in either light. The robot
        // covers 8 of 120 rows: the carpet's quantiles tolerate up to a
        // tenth of the samples being something else.
        let neutral = ([40u8, 140, 50], [210u8, 210, 210]);
        let cast = |[r, g, b]: [u8; 3]| [(r as u32 * 6 / 10) as u8, g, (b as u32 * 6 / 10) as u8];
        for (carpet, robot) in [neutral, (cast(neutral.0), cast(neutral.1))] {
            let found = run(&frame(carpet, robot, 8, 3));
            assert!(matches!(found.source, GreenSource::Estimated { .. }));
            let hsv = |[r, g, b]: [u8; 3]| rgb_to_hsv(r, g, b);
            assert!(found.thresholds.contains(hsv(carpet)), "{found:?}");
            assert!(!found.thresholds.contains(hsv(robot)), "{found:?}");
        }
        let robot_in_cast = cast(neutral.1);
        assert!(GreenThresholds::default().contains(rgb_to_hsv(
            robot_in_cast[0],
            robot_in_cast[1],
            robot_in_cast[2]
        )));
    }

    #[test]
    fn the_estimate_is_stable_under_noise() {
        let clean = run(&frame([40, 140, 50], [210, 210, 210], 20, 0));
        for noise in [2, 6, 10] {
            let noisy = run(&frame([40, 140, 50], [210, 210, 210], 20, noise));
            let (
                GreenSource::Estimated { peak_hue: a, .. },
                GreenSource::Estimated { peak_hue: b, .. },
            ) = (clean.source, noisy.source)
            else {
                panic!("{clean:?} {noisy:?}");
            };
            assert!(a.abs_diff(b) <= 2, "noise {noise}: peak {a} → {b}");
            let (t, u) = (clean.thresholds, noisy.thresholds);
            assert!(t.h_min.abs_diff(u.h_min) <= 12 && t.h_max.abs_diff(u.h_max) <= 12);
            assert!(t.s_min.abs_diff(u.s_min) <= 40, "{t:?} {u:?}");
        }
    }

    #[test]
    fn the_tracker_smooths_and_holds_then_falls_back() {
        let estimated = |h_min: u8| FieldColour {
            thresholds: GreenThresholds {
                h_min,
                h_max: 70,
                s_min: 80,
                s_max: 255,
                v_min: 20,
                v_max: 200,
            },
            source: GreenSource::Estimated {
                peak_hue: 60,
                support_permille: 900,
            },
        };
        let refused = FieldColour {
            thresholds: GreenThresholds::default(),
            source: GreenSource::Fallback(Fallback::NoGround),
        };
        let mut tracker = FieldColourTracker::new();
        assert_eq!(tracker.update(estimated(40)).thresholds.h_min, 40);
        // A quarter of the way: 40 + (56 − 40) / 4 = 44.
        assert_eq!(tracker.update(estimated(56)).thresholds.h_min, 44);
        for frame in 1..=HOLD_FRAMES {
            let held = tracker.update(refused);
            assert_eq!(held.source, GreenSource::Held { frames: frame });
            assert_eq!(held.thresholds.h_min, 44);
        }
        assert_eq!(tracker.update(refused), refused);
        assert_eq!(tracker.update(estimated(50)).thresholds.h_min, 50);
        // A jump beyond JUMP is taken at once.
        assert_eq!(tracker.update(estimated(50 + 17)).thresholds.h_min, 67);
    }

    proptest::proptest! {
        /// Any frame and start row: valid thresholds, never a panic.
        #[test]
        fn any_frame_gives_valid_thresholds(
            pixels in proptest::collection::vec(proptest::num::u8::ANY, 3 * 40 * 30),
            carpet in proptest::collection::vec(proptest::num::u8::ANY, 3),
            first_row in 0u32..40,
            bgr in proptest::bool::ANY,
        ) {
            // Half the rows random, half a random flat colour, so that
            // some frames have a dominant hue.
            let mut data = pixels;
            for pixel in data[3 * 40 * 15..].chunks_exact_mut(3) {
                pixel.copy_from_slice(&carpet);
            }
            let image = Image::with_layout(&data[..], 40, 30, 3, 120).unwrap();
            let order = if bgr { ChannelOrder::Bgr } else { ChannelOrder::Rgb };
            let found = estimate(&image, order, first_row, &GreenThresholds::default());
            proptest::prop_assert!(found.thresholds.is_valid(), "{:?}", found);
        }
    }

    #[test]
    fn quantiles_count_from_the_smallest_sample() {
        let mut histogram = Histogram::<256>::new();
        for value in [5u8, 1, 9, 3] {
            histogram.add(value);
        }
        // Sorted 1 3 5 9: rank ⌊p·4⌋.
        assert_eq!(histogram.quantile(0), 1);
        assert_eq!(histogram.quantile(250), 3);
        assert_eq!(histogram.quantile(500), 5);
        assert_eq!(histogram.quantile(990), 9);
    }
}
