//! Drawing on RGB images with `embedded-graphics`: lines, boxes and text in
//! its built-in monospace fonts, for the overlays and the evaluation plots.
//!
//! `embedded-graphics` was chosen over `imageproc` and `plotters` because it
//! needs no font file (`imageproc` and `plotters` render text from TrueType
//! fonts, found on the system or shipped), has no system dependencies, and is
//! `no_std`, so the same drawing code can serve a co-processor's debug
//! display. Its primitives are clipped to the image by the draw target.

use embedded_graphics::mono_font::{ascii::FONT_6X10, MonoTextStyleBuilder};
use embedded_graphics::pixelcolor::Rgb888;
use embedded_graphics::prelude::{
    DrawTarget, OriginDimensions, Pixel, Point, Primitive, RgbColor, Size,
};
use embedded_graphics::primitives::{Line, PrimitiveStyle, Rectangle};
use embedded_graphics::text::{Baseline, Text};
use embedded_graphics::Drawable;

use crate::image_file::RgbImage;

/// Width and height of a character of [`Canvas::text`], pixels.
pub const CHAR_SIZE: (i32, i32) = (6, 10);

/// An `embedded-graphics` draw target over an RGB image.
pub struct Canvas<'a> {
    image: &'a mut RgbImage,
}

impl<'a> Canvas<'a> {
    /// Draws on `image`.
    pub fn new(image: &'a mut RgbImage) -> Self {
        Self { image }
    }

    /// A one-pixel line from `from` to `to`, both ends included.
    pub fn line(&mut self, from: (i32, i32), to: (i32, i32), colour: [u8; 3]) {
        let line = Line::new(Point::new(from.0, from.1), Point::new(to.0, to.1));
        draw(
            line.into_styled(PrimitiveStyle::with_stroke(rgb(colour), 1)),
            self,
        );
    }

    /// The outline of the rectangle with corners `(x0, y0)` and `(x1, y1)`
    /// (both included), `width` pixels wide, drawn inwards.
    pub fn rectangle(&mut self, corner: (i32, i32), far: (i32, i32), colour: [u8; 3], width: u32) {
        let rectangle =
            Rectangle::with_corners(Point::new(corner.0, corner.1), Point::new(far.0, far.1));
        let style = PrimitiveStyle::with_stroke(rgb(colour), width);
        draw(rectangle.into_styled(style), self);
    }

    /// A filled rectangle of `size` with its top-left corner at `corner`.
    pub fn fill(&mut self, corner: (i32, i32), size: (u32, u32), colour: [u8; 3]) {
        let rectangle = Rectangle::new(Point::new(corner.0, corner.1), Size::new(size.0, size.1));
        draw(
            rectangle.into_styled(PrimitiveStyle::with_fill(rgb(colour))),
            self,
        );
    }

    /// `text` in the 6×10 font with its top-left corner at `corner`, on
    /// `background` if given. Returns the x just past its end.
    pub fn text(
        &mut self,
        corner: (i32, i32),
        text: &str,
        colour: [u8; 3],
        background: Option<[u8; 3]>,
    ) -> i32 {
        let mut style = MonoTextStyleBuilder::new()
            .font(&FONT_6X10)
            .text_color(rgb(colour));
        if let Some(background) = background {
            style = style.background_color(rgb(background));
        }
        let text = Text::with_baseline(
            text,
            Point::new(corner.0, corner.1),
            style.build(),
            Baseline::Top,
        );
        match text.draw(self) {
            Ok(end) => end.x,
            Err(never) => match never {},
        }
    }
}

fn rgb([r, g, b]: [u8; 3]) -> Rgb888 {
    Rgb888::new(r, g, b)
}

/// Draws a drawable whose target cannot fail.
fn draw<D: Drawable<Color = Rgb888>>(drawable: D, canvas: &mut Canvas<'_>) {
    match drawable.draw(canvas) {
        Ok(_) => {}
        Err(never) => match never {},
    }
}

impl OriginDimensions for Canvas<'_> {
    fn size(&self) -> Size {
        Size::new(self.image.width(), self.image.height())
    }
}

impl DrawTarget for Canvas<'_> {
    type Color = Rgb888;
    type Error = core::convert::Infallible;

    fn draw_iter<I>(&mut self, pixels: I) -> Result<(), Self::Error>
    where
        I: IntoIterator<Item = Pixel<Self::Color>>,
    {
        let (width, height) = (self.image.width() as usize, self.image.height() as usize);
        let data = self.image.as_mut_slice();
        for Pixel(point, colour) in pixels {
            let (Ok(x), Ok(y)) = (usize::try_from(point.x), usize::try_from(point.y)) else {
                continue;
            };
            if x < width && y < height {
                let i = (y * width + x) * 3;
                data[i..i + 3].copy_from_slice(&[colour.r(), colour.g(), colour.b()]);
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::image_file::rgb_image;

    fn blank(width: u32, height: u32) -> RgbImage {
        rgb_image(vec![0; (width * height * 3) as usize], width, height).unwrap()
    }

    fn lit(image: &RgbImage) -> Vec<(u32, u32)> {
        let mut out = Vec::new();
        for y in 0..image.height() {
            for x in 0..image.width() {
                let i = ((y * image.width() + x) * 3) as usize;
                if image.as_slice()[i..i + 3] != [0, 0, 0] {
                    out.push((x, y));
                }
            }
        }
        out
    }

    #[test]
    fn lines_and_boxes_hit_the_pixels_they_name_and_clip() {
        let mut image = blank(8, 6);
        Canvas::new(&mut image).line((1, 2), (5, 2), [255, 0, 0]);
        assert_eq!(lit(&image), (1..=5).map(|x| (x, 2)).collect::<Vec<_>>());
        // A diagonal one leaves the image: only the pixels inside are drawn.
        let mut image = blank(4, 4);
        Canvas::new(&mut image).line((-2, -2), (6, 6), [0, 255, 0]);
        assert_eq!(lit(&image), vec![(0, 0), (1, 1), (2, 2), (3, 3)]);
        let mut image = blank(6, 6);
        Canvas::new(&mut image).rectangle((1, 1), (4, 3), [0, 0, 255], 1);
        let outline: Vec<(u32, u32)> = lit(&image);
        assert_eq!(outline.len(), 2 * 4 + 2);
        assert!(outline
            .iter()
            .all(|&(x, y)| x == 1 || x == 4 || y == 1 || y == 3));
    }

    #[test]
    fn text_lands_in_its_cells() {
        let mut image = blank(40, 12);
        let end = Canvas::new(&mut image).text((2, 1), "ab", [255, 255, 255], Some([1, 1, 1]));
        assert_eq!(end, 2 + 2 * CHAR_SIZE.0);
        // The background fills exactly the two 6×10 cells.
        assert_eq!(lit(&image).len(), (2 * CHAR_SIZE.0 * CHAR_SIZE.1) as usize);
        assert!(lit(&image)
            .iter()
            .all(|&(x, y)| (2..14).contains(&x) && (1..11).contains(&y)));
    }
}
