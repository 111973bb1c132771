//! Where the expansion writes ([`Sink`]): an S or L map image, a window of
//! its rows, or a pair of them filled in one pass. Each sink turns a cell or
//! an exact sample into its map's fixed-point format.

use super::expand::fill_bilinear;
use super::format::{to_fixed, LineWidthFormat, MapFormat, ScaleFormat, EXTRA_BITS};
use super::grid::{Cell, Sample};
use crate::image::Image;

/// Where expanded values go: one map, or two at once. The methods are the
/// expansion's internals; [`MapOutput`] is the public face.
pub trait Sink {
    /// The maps this output holds: (S, L).
    fn maps(&self) -> (bool, bool);
    /// Whether every map of the output is a single-channel `width × height`
    /// image.
    fn fits(&self, width: u32, height: u32) -> bool;
    /// Bilinear expansion of a cell whose corners all see the ground.
    fn bilinear(&mut self, cell: &Cell);
    /// A cell that sees no ground.
    fn sky(&mut self, cell: &Cell);
    /// One exactly evaluated pixel.
    fn pixel(&mut self, x: u32, y: u32, sample: &Sample);
}

/// The element type of a map image names its fixed-point format: `u32` is
/// S (Q16.16 px/m), `u16` is L (Q10.6 px).
pub trait MapElement: Copy {
    /// The format.
    type Format: MapFormat<Value = Self>;
    /// The maps an image of this element holds: (S, L).
    const MAPS: (bool, bool);
}

impl MapElement for u32 {
    type Format = ScaleFormat;
    const MAPS: (bool, bool) = (true, false);
}

impl MapElement for u16 {
    type Format = LineWidthFormat;
    const MAPS: (bool, bool) = (false, true);
}

impl<C: AsRef<[T]> + AsMut<[T]>, T: MapElement> Sink for Image<C, T> {
    fn maps(&self) -> (bool, bool) {
        T::MAPS
    }

    fn fits(&self, width: u32, height: u32) -> bool {
        self.width() == width && self.height() == height && self.channels() == 1
    }

    fn bilinear(&mut self, cell: &Cell) {
        fill_bilinear::<T::Format, C>(self, 0, cell);
    }

    fn sky(&mut self, cell: &Cell) {
        fill_sky(self, 0, cell);
    }

    fn pixel(&mut self, x: u32, y: u32, sample: &Sample) {
        write_pixel(self, 0, x, y, sample);
    }
}

/// Some rows of a map: `image`'s row 0 is map row `first`; what the
/// expansion writes elsewhere is dropped.
pub(super) struct RowWindow<'a, C, T> {
    pub(super) image: &'a mut Image<C, T>,
    pub(super) first: u32,
    pub(super) element: core::marker::PhantomData<T>,
}

impl<C: AsRef<[T]> + AsMut<[T]>, T: MapElement> Sink for RowWindow<'_, C, T> {
    fn maps(&self) -> (bool, bool) {
        T::MAPS
    }

    fn fits(&self, width: u32, _height: u32) -> bool {
        self.image.width() == width && self.image.channels() == 1
    }

    fn bilinear(&mut self, cell: &Cell) {
        fill_bilinear::<T::Format, C>(self.image, self.first, cell);
    }

    fn sky(&mut self, cell: &Cell) {
        fill_sky(self.image, self.first, cell);
    }

    fn pixel(&mut self, x: u32, y: u32, sample: &Sample) {
        write_pixel(self.image, self.first, x, y, sample);
    }
}

/// The map rows of `cell` that `out` holds, its row 0 being map row `first`.
pub(super) fn rows_held<C: AsRef<[T]>, T>(
    out: &Image<C, T>,
    first: u32,
    cell: &Cell,
) -> core::ops::RangeInclusive<u32> {
    let last = first.saturating_add(out.height() - 1);
    cell.y0.max(first)..=cell.y1.min(last)
}

fn fill_sky<C: AsRef<[T]> + AsMut<[T]>, T: MapElement>(
    out: &mut Image<C, T>,
    first: u32,
    cell: &Cell,
) {
    for y in rows_held(out, first, cell) {
        let row = out.row_mut(y - first);
        if let Some(span) = row.get_mut(cell.x0 as usize..=cell.x1 as usize) {
            span.fill(T::Format::NO_GROUND);
        }
    }
}

fn write_pixel<C: AsRef<[T]> + AsMut<[T]>, T: MapElement>(
    out: &mut Image<C, T>,
    first: u32,
    x: u32,
    y: u32,
    sample: &Sample,
) {
    if y < first || y - first >= out.height() {
        return;
    }
    let value = if sample.sees_ground() {
        // Saturating: a sample beyond the format (an exact pixel whose S or
        // L no node bounds) stores the format's largest value, not a
        // wrapped one.
        T::Format::from_raw(
            to_fixed::<T::Format>(sample).saturating_add(1 << (EXTRA_BITS - 1)) >> EXTRA_BITS,
        )
    } else {
        T::Format::NO_GROUND
    };
    if let Some(pixel) = out.row_mut(y - first).get_mut(x as usize) {
        *pixel = value;
    }
}

impl<T: Sink + ?Sized> Sink for &mut T {
    fn maps(&self) -> (bool, bool) {
        (**self).maps()
    }

    fn fits(&self, width: u32, height: u32) -> bool {
        (**self).fits(width, height)
    }

    fn bilinear(&mut self, cell: &Cell) {
        (**self).bilinear(cell);
    }

    fn sky(&mut self, cell: &Cell) {
        (**self).sky(cell);
    }

    fn pixel(&mut self, x: u32, y: u32, sample: &Sample) {
        (**self).pixel(x, y, sample);
    }
}

impl<A: Sink, B: Sink> Sink for (A, B) {
    fn maps(&self) -> (bool, bool) {
        let ((scale_a, line_a), (scale_b, line_b)) = (self.0.maps(), self.1.maps());
        (scale_a || scale_b, line_a || line_b)
    }

    fn fits(&self, width: u32, height: u32) -> bool {
        self.0.fits(width, height) && self.1.fits(width, height)
    }

    fn bilinear(&mut self, cell: &Cell) {
        self.0.bilinear(cell);
        self.1.bilinear(cell);
    }

    fn sky(&mut self, cell: &Cell) {
        self.0.sky(cell);
        self.1.sky(cell);
    }

    fn pixel(&mut self, x: u32, y: u32, sample: &Sample) {
        self.0.pixel(x, y, sample);
        self.1.pixel(x, y, sample);
    }
}
