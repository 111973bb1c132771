//! The back half the frame and strips drivers share, and their retry
//! policy.
//!
//! [`run`] checks the inputs, computes the scale grid (the first ground
//! row, so the band, and the line-width map) and the field colour, then runs
//! passes. A pass is the pixel stages on a [`Schedule`] (serially here, or
//! a driver's own [`BandStages`]), the line removal, the labelling and the
//! boundary scan. Each pass ends in an [`Outcome`]; [`next_schedule`], the
//! one place that decides, says whether the result stands or which
//! schedule runs next. Every chain of schedules ends on the serial whole
//! frame, whose result always stands, so the result is always the whole
//! frame's.

use core::ops::Range;

use glam::Vec2;

use super::band::Band;
use super::Buffers;
use crate::image::Image;
use crate::obstacle::stages::colour::NOT_GREEN;
use crate::obstacle::stages::distance::distance_transform;
use crate::obstacle::stages::field_colour::FieldColour;
use crate::obstacle::stages::opening::MorphologyScratch;
use crate::obstacle::stages::points::scan_boundaries;
use crate::obstacle::stages::threshold::{take_green_cell, SurvivorTest};
use crate::obstacle::stages::{clusters::label_clusters, green_filter, objects, open, GreenFilter};
use crate::obstacle::{Buffer, GreenMode, ObstacleConfig, ObstacleError, Obstacles, Stage};
use crate::projection::CameraGeometry;
use crate::scale_map::{MapTransform, RayTable, ScaleGrid};

/// Where a pass runs the pixel stages.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum Schedule {
    /// In the driver's [`BandStages`], on the band.
    Strips(Band),
    /// Serially, on the band (or the whole frame).
    Serial(Band),
}

impl Schedule {
    fn band(self) -> Band {
        match self {
            Self::Strips(band) | Self::Serial(band) => band,
        }
    }
}

/// How a pass ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum Outcome {
    /// Every survivor and foot is the whole frame's.
    Exact,
    /// The line removal met a dead threshold that the band's first row or
    /// the bounded distance could have changed.
    Undecided,
    /// A cluster's lowest pixel had the bounded distance: its foot walk
    /// needs the true one.
    FootSaturated,
}

/// The retry policy: after a pass on `schedule` ended in `outcome`, the
/// schedule to run next, or `None` where the result stands. Strips fall
/// back to the serial band, the serial band to the whole frame; the serial
/// whole frame is the reference and always stands.
pub(super) fn next_schedule(schedule: Schedule, outcome: Outcome, first: Band) -> Option<Schedule> {
    match (schedule, outcome) {
        (_, Outcome::Exact) => None,
        (Schedule::Strips(_), _) => Some(Schedule::Serial(first)),
        (Schedule::Serial(band), Outcome::Undecided) if band != Band::WHOLE_FRAME => {
            Some(Schedule::Serial(Band::WHOLE_FRAME))
        }
        (Schedule::Serial(_), _) => None,
    }
}

/// What the pixel stages read: the frame and stage 1's inputs (the
/// settings among them).
pub(super) struct PixelInputs<'a, CF> {
    pub(super) frame: &'a Image<CF, u8>,
    pub(super) filter: GreenFilter<'a>,
}

/// The line removal of rows `rows` of the frame, `distance` and `labels`
/// holding those rows: whether every span was decided as on the whole
/// frame ([`LineRemoval::run`] with the pass's grid, test and band).
pub(super) type LineJob<'j> =
    dyn Fn(Range<u32>, &[u16], &mut [u16]) -> Result<bool, ObstacleError> + Sync + 'j;

/// Pixel stages that a driver schedules itself (the strips): the green
/// filter, the opening and the distance over the band, into the frame's
/// mask and distance buffers, the distance saturated at [`Self::saturation`],
/// then the line removal of the rows whose distance it computed.
pub(super) trait BandStages<CF> {
    /// Where the distance saturates, 1/5 px.
    fn saturation(&self) -> u16;

    /// Runs the stages over `band` into `buffers` (the mask, the distance,
    /// and the label buffer from the band's distance start on): above the
    /// band the mask is [`NOT_GREEN`] and the distance `u16::MAX`. `lines`
    /// runs on the rows from the band's distance start; returns whether
    /// every span was decided.
    fn run(
        &mut self,
        inputs: &PixelInputs<'_, CF>,
        band: Band,
        buffers: (&mut [u8], &mut [u16], &mut [u16]),
        lines: &LineJob<'_>,
    ) -> Result<bool, ObstacleError>;
}

/// Runs the whole pipeline on one frame, with the pixel stages first in
/// `band_stages` where given; see the module documentation.
#[allow(clippy::too_many_arguments)]
pub(super) fn run<CF, const NODES: usize, const N: usize, const K: usize>(
    frame: &Image<CF, u8>,
    geometry: &CameraGeometry,
    config: &ObstacleConfig,
    grid: &mut ScaleGrid<NODES>,
    buffers: Buffers<'_>,
    mut band_stages: Option<&mut dyn BandStages<CF>>,
    out: &mut Obstacles<N, K>,
    mut stage_done: impl FnMut(Stage),
) -> Result<(), ObstacleError>
where
    CF: AsRef<[u8]> + Sync,
{
    *out = Obstacles::default();
    if !config.is_valid() {
        return Err(ObstacleError::InvalidConfig);
    }
    let intrinsics = geometry.model().intrinsics();
    let (width, height) = (intrinsics.width, intrinsics.height);
    if frame.width() != width || frame.height() != height || frame.channels() != 3 {
        return Err(ObstacleError::FrameMismatch { width, height });
    }
    if buffers.size() != (width, height) {
        let (width, height) = buffers.size();
        return Err(ObstacleError::BuffersMismatch { width, height });
    }
    let Buffers {
        width: _,
        height: _,
        mask,
        temp,
        distance,
        labels,
        counts,
        row,
        parents,
        seen,
        green_lut,
        hs_table,
        rays,
        field_colour,
        mut field_model,
        field_lut,
    } = buffers;
    let pixels = (width as usize) * (height as usize);
    let labels = labels
        .get_mut(..pixels)
        .ok_or(ObstacleError::BuffersTooSmall {
            buffer: Buffer::Labels,
            needed: pixels,
        })?;

    // The scale grid: where the ground starts, and the line-width map.
    grid.compute(
        geometry,
        width,
        height,
        MapTransform::IDENTITY,
        config.grid_config(),
    )?;
    stage_done(Stage::ScaleGrid);
    // The band of rows the pixel stages process (see `Band`): a guess from
    // the first ground row, proved by the line removal, else the whole frame.
    let first_band = Band::below(grid.first_ground_row(), height, config);
    // The green filter: the configured thresholds, or the field model of
    // the frame, seeded by thresholds estimated below the horizon.
    let green = match config.green_mode {
        GreenMode::Fixed => FieldColour::fixed(config.thresholds),
        GreenMode::Auto => {
            let parts = field_model.as_mut().ok_or(ObstacleError::NoFieldModel)?;
            parts.start(width, height, grid.first_ground_row());
            parts.sample_frame(frame, config.channel_order);
            parts.build(
                geometry,
                &config.thresholds,
                |estimate| match field_colour {
                    Some(tracker) => tracker.update(estimate),
                    None => estimate,
                },
            )
        }
    };
    let model = match config.green_mode {
        GreenMode::Fixed => None,
        GreenMode::Auto => field_model.as_ref().and_then(|parts| parts.model()),
    };
    // The model's lookup table, where the seed's table serves this frame.
    let mut field_lut = field_lut;
    let field_test = match (model, &green_lut, field_lut.as_mut()) {
        (Some(model), Some(lut), Some(table)) if *lut.thresholds() == green.thresholds => {
            table.update(lut, model.colours())
        }
        _ => None,
    };
    out.green = green;
    out.field_model = model.map(|model| model.summary());
    let field_model_summary = out.field_model;
    let inputs = PixelInputs {
        frame,
        filter: GreenFilter {
            config,
            green,
            green_lut: green_lut.as_ref(),
            hs_table: hs_table.as_ref(),
            model,
            field_lut: field_test,
        },
    };
    let test = SurvivorTest::new(config);
    let mut schedule = match band_stages {
        Some(_) => Schedule::Strips(first_band),
        None => Schedule::Serial(first_band),
    };
    let grid: &ScaleGrid<NODES> = grid;
    loop {
        let band = schedule.band();
        // 1 to 4. The pixel stages, then the line removal: the survivor
        // test against the line-width map span by span, into the label
        // buffer (survivors 1, the rest 0). Plain spans are never stored:
        // the test needs only two distance thresholds per span.
        let strips = match schedule {
            Schedule::Strips(_) => band_stages.as_deref_mut(),
            Schedule::Serial(_) => None,
        };
        // The strips' distance saturates; the serial one does not.
        let saturation = strips.as_ref().map(|stages| stages.saturation());
        let lines = LineRemoval {
            grid,
            rays: rays.as_ref(),
            test: &test,
            band,
            saturation,
            width,
        };
        let proved = match strips {
            Some(stages) => {
                let lines = |rows: Range<u32>, distance: &[u16], labels: &mut [u16]| {
                    lines.run(rows, distance, labels)
                };
                // The strips remove the lines of their distance rows; the
                // rows above the band's distance start (distance
                // `u16::MAX`) are removed here, after them.
                let split = (band.distance_start.min(height) as usize) * width as usize;
                let (labels_above, labels_band) = labels.split_at_mut(split.min(pixels));
                let buffers = (&mut *mask, &mut *distance, labels_band);
                let in_strips = stages.run(&inputs, band, buffers, &lines)?;
                let distance_above = distance.get(..split).unwrap_or_default();
                let rows_above = 0..band.distance_start.min(height);
                let above = lines_above_band(&lines, rows_above, distance_above, labels_above)?;
                stage_done(Stage::GreenFilter);
                stage_done(Stage::Opening);
                stage_done(Stage::DistanceTransform);
                in_strips & above
            }
            None => {
                let scratch = MorphologyScratch {
                    counts: &mut *counts,
                    row: &mut *row,
                };
                let buffers = (&mut *mask, &mut *temp, &mut *distance);
                serial_pixel_stages(&inputs, band, buffers, scratch, &mut stage_done)?;
                lines.run(0..height, distance, labels)?
            }
        };
        stage_done(Stage::LineRemoval);
        let mut labels = Image::new(&mut *labels, width, height)?;
        let distance = Image::new(&*distance, width, height)?;
        let outcome = if proved {
            Outcome::Exact
        } else {
            Outcome::Undecided
        };
        if let Some(next) = next_schedule(schedule, outcome, first_band) {
            log::debug!("obstacles: {outcome:?} on {schedule:?}; again on {next:?}");
            schedule = next;
            continue;
        }
        // 5. Clusters.
        out.band_start_row = band.distance_start;
        let labelling = label_clusters(&mut labels, parents)?;
        out.clusters = labelling.clusters;
        stage_done(Stage::Clusters);
        // 6. Boundary scan, foot walk, projection, range filter.
        let saturated = scan_boundaries(
            &labels,
            labelling.rows,
            &distance,
            saturation,
            geometry,
            config,
            seen,
            out,
        );
        let outcome = if saturated {
            Outcome::FootSaturated
        } else {
            Outcome::Exact
        };
        if let Some(next) = next_schedule(schedule, outcome, first_band) {
            log::debug!("obstacles: {outcome:?} on {schedule:?}; again on {next:?}");
            *out = Obstacles::default();
            out.green = green;
            out.field_model = field_model_summary;
            schedule = next;
            continue;
        }
        objects::find_objects(config, seen, out);
        stage_done(Stage::BoundaryScan);
        return Ok(());
    }
}

/// Stage 4 as a pass runs it: the grid's line-width map, the survivor
/// test, and what proves a span decided (the band, the distance's
/// saturation).
struct LineRemoval<'a, const NODES: usize> {
    grid: &'a ScaleGrid<NODES>,
    rays: Option<&'a RayTable<&'a [Vec2]>>,
    test: &'a SurvivorTest,
    band: Band,
    saturation: Option<u16>,
    width: u32,
}

impl<const NODES: usize> LineRemoval<'_, NODES> {
    /// The line removal of the frame's rows `rows`, `distance` and `labels`
    /// holding those rows: whether every span was decided as on the whole
    /// frame. A cell with no distance above 0 (all green, most of the
    /// field) has no survivors whatever L: it is written without its L.
    #[inline(always)]
    fn run(
        &self,
        rows: Range<u32>,
        distance: &[u16],
        labels: &mut [u16],
    ) -> Result<bool, ObstacleError> {
        if rows.is_empty() {
            return Ok(true);
        }
        let width = self.width;
        let (first, count) = (rows.start, rows.end - rows.start);
        let distance = Image::new(distance, width, count)?;
        let mut labels = Image::new(labels, width, count)?;
        let Self {
            test,
            band,
            saturation,
            ..
        } = *self;
        let mut proved = true;
        self.grid.visit_line_width_rows(
            rows,
            &mut labels,
            self.rays,
            |labels, columns, rows| take_green_cell(&distance, labels, first, columns, rows),
            |span, y, x_start, line| {
                let x_start = x_start as usize;
                let Some(distances) = distance.row(y - first).get(x_start..x_start + span.len())
                else {
                    span.fill(0);
                    return;
                };
                let largest_dead = test.apply(span, distances, line);
                proved &= band.decides(y, largest_dead)
                    & saturation.is_none_or(|bound| largest_dead.is_none_or(|d| d < bound as u32));
            },
        )?;
        Ok(proved)
    }
}

/// The line removal of the rows above the band's distance start, which
/// no strip holds (distance `u16::MAX`, sky). Its own function, so that a
/// profile counts it apart from the strips (`benches/callgrind_obstacles.py`).
#[inline(never)]
fn lines_above_band(
    lines: &LineJob<'_>,
    rows: Range<u32>,
    distance: &[u16],
    labels: &mut [u16],
) -> Result<bool, ObstacleError> {
    lines(rows, distance, labels)
}

/// Stages 1 to 3 over the band on one thread: green filter, opening,
/// distance transform. Above the band the mask is [`NOT_GREEN`] and the
/// distance `u16::MAX` (not computed).
fn serial_pixel_stages<CF: AsRef<[u8]>>(
    inputs: &PixelInputs<'_, CF>,
    band: Band,
    (mask, temp, distance): (&mut [u8], &mut [u8], &mut [u16]),
    scratch: MorphologyScratch<'_>,
    stage_done: &mut impl FnMut(Stage),
) -> Result<(), ObstacleError> {
    let PixelInputs { frame, filter } = inputs;
    let config = filter.config;
    let (width, height) = (frame.width(), frame.height());
    let pixels = mask.len().min(distance.len());
    let row_start = |y: u32| (y as usize * width as usize).min(pixels);
    let (mask_above, mask) = mask.split_at_mut(row_start(band.mask_start));
    mask_above.fill(NOT_GREEN);
    let (distance_above, distance) = distance.split_at_mut(row_start(band.distance_start));
    distance_above.fill(u16::MAX);
    let Some(frame) = frame.rows_from(band.mask_start) else {
        // No ground in the frame: nothing to process.
        stage_done(Stage::GreenFilter);
        stage_done(Stage::Opening);
        stage_done(Stage::DistanceTransform);
        return Ok(());
    };
    let rows = frame.height();
    let mut mask = Image::new(mask, width, rows)?;
    // 1. Green filter.
    green_filter(&frame, band.mask_start, filter, &mut mask)?;
    stage_done(Stage::GreenFilter);
    // 2. Opening.
    if config.opening_radius > 0 {
        let band_pixels = mask.as_slice().len();
        let temp = temp
            .get_mut(..band_pixels)
            .ok_or(ObstacleError::BuffersTooSmall {
                buffer: Buffer::Temp,
                needed: band_pixels,
            })?;
        let mut temp = Image::new(temp, width, rows)?;
        open(config, &mut mask, &mut temp, scratch)?;
    }
    stage_done(Stage::Opening);
    // 3. Distance transform, from the band's distance start.
    let opened = mask.as_slice();
    let offset = (band.distance_start - band.mask_start) as usize * width as usize;
    if let Some(opened) = opened.get(offset..).filter(|rest| !rest.is_empty()) {
        let rows = height - band.distance_start;
        let opened = Image::new(opened, width, rows)?;
        let mut distance = Image::new(distance, width, rows)?;
        distance_transform(&opened, &mut distance)?;
    }
    stage_done(Stage::DistanceTransform);
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_chain_of_schedules_ends_on_one_that_stands() {
        let first = Band {
            mask_start: 10,
            distance_start: 12,
        };
        let outcomes = [Outcome::Exact, Outcome::Undecided, Outcome::FootSaturated];
        for start in [Schedule::Strips(first), Schedule::Serial(first)] {
            // Any sequence of outcomes: at most two retries, never back to
            // strips, and the serial whole frame always stands.
            for a in outcomes {
                for b in outcomes {
                    for c in outcomes {
                        let mut schedule = start;
                        let mut retries = 0;
                        for outcome in [a, b, c] {
                            match next_schedule(schedule, outcome, first) {
                                Some(next) => {
                                    assert!(matches!(next, Schedule::Serial(_)));
                                    schedule = next;
                                    retries += 1;
                                }
                                None => break,
                            }
                        }
                        assert!(retries <= 2, "{start:?} {a:?} {b:?} {c:?}");
                    }
                }
            }
        }
        let whole = Schedule::Serial(Band::WHOLE_FRAME);
        for outcome in outcomes {
            assert_eq!(next_schedule(whole, outcome, first), None);
        }
        assert_eq!(
            next_schedule(Schedule::Serial(first), Outcome::Undecided, first),
            Some(whole)
        );
        assert_eq!(
            next_schedule(Schedule::Strips(first), Outcome::FootSaturated, first),
            Some(Schedule::Serial(first))
        );
    }
}
