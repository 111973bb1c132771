//! The field model's memory ([`FieldModelStorage`]), borrowed by the
//! drivers as [`FieldModelParts`]: the thumbnail, the per-cell arrays of the
//! regions, the colour tables and the last model's layout, summary and seed.

use super::{regions, table, FieldModel, FieldModelSummary, Layout, FIELD, MAX_CELLS, TABLE_WORDS};
use crate::image::{ChannelOrder, Image};
use crate::obstacle::stages::colour::{rgb_to_hsv, GreenThresholds, Hsv};
use crate::obstacle::stages::field_colour::{self, FieldColour};
use crate::projection::CameraGeometry;

/// The field model's memory for up to `CELLS` cells: zeroed when new (a
/// `static` lands in `.bss`). Between frames it keeps the last model, which
/// the row-streaming driver applies to the next frame.
#[derive(Clone)]
pub struct FieldModelStorage<const CELLS: usize> {
    thumbnail: [[u8; 3]; CELLS],
    labels: [u16; CELLS],
    sizes: [u16; CELLS],
    flags: [u8; CELLS],
    colours: [u32; TABLE_WORDS],
    twice: [u32; TABLE_WORDS],
    layout: Option<Layout>,
    sampling: Option<Layout>,
    summary: FieldModelSummary,
    seed: FieldColour,
}

impl<const CELLS: usize> FieldModelStorage<CELLS> {
    /// Empty storage, holding no model.
    pub const fn new() -> Self {
        Self {
            thumbnail: [[0; 3]; CELLS],
            labels: [0; CELLS],
            sizes: [0; CELLS],
            flags: [0; CELLS],
            colours: [0; TABLE_WORDS],
            twice: [0; TABLE_WORDS],
            layout: None,
            sampling: None,
            summary: FieldModelSummary {
                step: 0,
                cells: 0,
                field_cells: 0,
                admitted_regions: 0,
                unexamined_regions: 0,
                field_value: 0,
            },
            seed: FieldColour::fixed(GreenThresholds::DEFAULT),
        }
    }

    /// The storage as the drivers take it.
    pub fn parts(&mut self) -> FieldModelParts<'_> {
        FieldModelParts {
            thumbnail: &mut self.thumbnail,
            labels: &mut self.labels,
            sizes: &mut self.sizes,
            flags: &mut self.flags,
            colours: &mut self.colours,
            twice: &mut self.twice,
            layout: &mut self.layout,
            sampling: &mut self.sampling,
            summary: &mut self.summary,
            seed: &mut self.seed,
        }
    }
}

impl<const CELLS: usize> FieldModelStorage<CELLS> {
    /// The last model built, if any.
    pub fn model(&self) -> Option<FieldModel<'_>> {
        FieldModel::of(
            self.layout,
            &self.flags,
            &self.colours,
            self.summary,
            self.seed,
        )
    }
}

impl<const CELLS: usize> Default for FieldModelStorage<CELLS> {
    fn default() -> Self {
        Self::new()
    }
}

/// A [`FieldModelStorage`] borrowed, of any size: what a driver holds.
pub struct FieldModelParts<'a> {
    thumbnail: &'a mut [[u8; 3]],
    labels: &'a mut [u16],
    sizes: &'a mut [u16],
    flags: &'a mut [u8],
    colours: &'a mut [u32; TABLE_WORDS],
    twice: &'a mut [u32; TABLE_WORDS],
    layout: &'a mut Option<Layout>,
    sampling: &'a mut Option<Layout>,
    summary: &'a mut FieldModelSummary,
    seed: &'a mut FieldColour,
}

impl FieldModelParts<'_> {
    /// Cells the storage holds.
    pub fn capacity(&self) -> usize {
        self.labels
            .len()
            .min(self.thumbnail.len())
            .min(self.sizes.len())
            .min(self.flags.len())
            .min(MAX_CELLS)
    }

    /// Starts sampling a `width × height` frame whose ground starts at
    /// `first_row` (none: the frame is not sampled). The last model stays
    /// in place until [`Self::build`].
    pub fn start(&mut self, width: u32, height: u32, first_row: Option<u32>) {
        *self.sampling =
            first_row.and_then(|first| Layout::new(width, height, first, self.capacity()));
    }

    /// Takes frame row `y` (`3 · width` bytes) into the thumbnail, if it is a
    /// sample row of the frame being sampled.
    pub fn sample_row(&mut self, y: u32, pixels: &[u8], order: ChannelOrder) {
        self.split().1.sample_row(y, pixels, order);
    }

    /// The last model and a sampler of the frame being sampled at once:
    /// the row-streaming driver applies the one while it fills the other.
    pub fn split(&mut self) -> (Option<FieldModel<'_>>, Sampler<'_>) {
        let model = FieldModel::of(
            *self.layout,
            self.flags,
            self.colours,
            *self.summary,
            *self.seed,
        );
        let sampler = Sampler {
            thumbnail: self.thumbnail,
            layout: *self.sampling,
        };
        (model, sampler)
    }

    /// Samples every row of `frame` (the sampled frame's, from its top).
    pub fn sample_frame<C: AsRef<[u8]>>(&mut self, frame: &Image<C, u8>, order: ChannelOrder) {
        let Some(layout) = *self.sampling else {
            return;
        };
        for row in 0..layout.rows {
            let y = layout.pixel(0, row).1;
            if y < frame.height() {
                self.sample_row(y, frame.row(y), order);
            }
        }
    }

    /// Builds the model of the sampled frame: the seed thresholds from the
    /// thumbnail (through `smooth`, a [`field_colour::FieldColourTracker`]'s
    /// update or the identity), then regions and colours. Returns the
    /// thresholds; the model is then [`Self::model`]. Without a sampled
    /// frame the thresholds are `configured` and no model is kept.
    pub fn build(
        &mut self,
        geometry: &CameraGeometry,
        configured: &GreenThresholds,
        smooth: impl FnOnce(FieldColour) -> FieldColour,
    ) -> FieldColour {
        let Some(layout) = self.sampling.take() else {
            *self.layout = None;
            return smooth(field_colour::estimate_from_samples(|_| {}, configured));
        };
        let cells = layout.cells();
        let thumbnail = self.thumbnail.get(..cells).unwrap_or_default();
        let seed = smooth(field_colour::estimate_from_samples(
            |visit: &mut dyn FnMut(Hsv)| {
                for &[r, g, b] in thumbnail {
                    visit(rgb_to_hsv(r, g, b));
                }
            },
            configured,
        ));
        let found = regions::find_field(
            &layout,
            thumbnail,
            &seed.thresholds,
            geometry,
            regions::Scratch {
                labels: self.labels,
                sizes: self.sizes,
                flags: self.flags,
            },
        );
        *self.summary = FieldModelSummary {
            step: layout.step.min(u16::MAX as u32) as u16,
            cells: cells.min(u16::MAX as usize) as u16,
            ..found
        };
        *self.seed = seed;
        if found.field_cells == 0 {
            // No field at all: the seed thresholds alone, ungated.
            *self.layout = None;
            return seed;
        }
        table::build(
            thumbnail,
            self.flags.get(..cells).unwrap_or_default(),
            FIELD,
            self.colours,
            self.twice,
        );
        *self.layout = Some(layout);
        seed
    }

    /// The last model built, if any.
    pub fn model(&self) -> Option<FieldModel<'_>> {
        FieldModel::of(
            *self.layout,
            self.flags,
            self.colours,
            *self.summary,
            *self.seed,
        )
    }

    /// The summary of the last model built.
    pub fn summary(&self) -> FieldModelSummary {
        *self.summary
    }
}

/// Fills the thumbnail of the frame being sampled ([`FieldModelParts::split`]).
pub struct Sampler<'a> {
    thumbnail: &'a mut [[u8; 3]],
    layout: Option<Layout>,
}

impl Sampler<'_> {
    /// Takes frame row `y` (`3 · width` bytes) into the thumbnail, if it is
    /// a sample row.
    pub fn sample_row(&mut self, y: u32, pixels: &[u8], order: ChannelOrder) {
        let Some(layout) = self.layout else {
            return;
        };
        let Some(row) = layout.sample_row(y) else {
            return;
        };
        let start = (row * layout.columns) as usize;
        let cells = self
            .thumbnail
            .get_mut(start..start + layout.columns as usize)
            .unwrap_or_default();
        for (column, cell) in cells.iter_mut().enumerate() {
            let x = layout.pixel(column as u32, row).0 as usize;
            if let Some(pixel) = pixels.get(3 * x..3 * x + 3) {
                let (r, g, b) = order.split(pixel);
                *cell = [r, g, b];
            }
        }
    }
}
