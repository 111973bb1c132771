//! Network input tensors: the camera frame letterboxed to the network's size
//! as planar RGB `f32` in 0..1, and the S channel built directly at network
//! resolution from the scale grid (never by resizing a full-resolution map).
//!
//! The letterbox keeps the aspect ratio: `scale = min(W_net / W, H_net / H)`,
//! the resized image is centred and the rest padded with [`PAD_VALUE`]. Pixel
//! centres map as `camera = (net - pad + 0.5) / scale - 0.5`. Resampling is
//! bilinear in integer arithmetic (Q8 weights from per-row and per-column
//! tables), so no float is computed per pixel except the final `/ 255`.

use glam::Vec2;

use crate::image::{ChannelOrder, Image};
use crate::scale_map::{
    Evaluation, MapTransform, RayTable, ScaleGrid, ScaleMapError, NO_GROUND_SCALE, SCALE_FRAC_BITS,
};

/// Version tag of [`s_channel_value`], written into network metadata.
pub const S_CHANNEL_VERSION: &str = "s-linear-512-v1";
/// S value (px/m, in network-input pixels) that maps to 1.0 in the S channel.
pub const S_CHANNEL_PX_PER_M: f32 = 512.0;

/// The one normalisation of S into a network input channel, used by training
/// and inference alike: `S / 512 px/m`, and `0.0` where the pixel sees no
/// ground. Version [`S_CHANNEL_VERSION`].
///
/// ```
/// use pitchvision_core::scale_map::NO_GROUND_SCALE;
/// use pitchvision_core::tensor::s_channel_value;
/// assert_eq!(s_channel_value(256 << 16), 0.5);
/// assert_eq!(s_channel_value(NO_GROUND_SCALE), 0.0);
/// ```
pub fn s_channel_value(scale_q16: u32) -> f32 {
    if scale_q16 == NO_GROUND_SCALE {
        0.0
    } else {
        scale_q16 as f32 * (1.0 / ((1u32 << SCALE_FRAC_BITS) as f32 * S_CHANNEL_PX_PER_M))
    }
}

/// Value of padded pixels in every channel (114 / 255, the YOLO convention).
pub const PAD_VALUE: f32 = 114.0 / 255.0;

/// Why a tensor could not be filled.
#[derive(Clone, Copy, Debug, PartialEq)]
#[non_exhaustive]
pub enum TensorError {
    /// The output slice is shorter than `channels · width · height`.
    OutputTooSmall {
        /// Elements needed.
        needed: usize,
    },
    /// The frame is not a 3-channel image.
    NotRgb,
    /// A size is zero.
    ZeroSize,
    /// A letterbox whose inner image does not fit its network input (one
    /// built by hand rather than by [`Letterbox::new`]).
    InvalidLetterbox,
    /// The S grid failed.
    ScaleMap(ScaleMapError),
}

impl core::fmt::Display for TensorError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            Self::OutputTooSmall { needed } => write!(f, "tensor buffer needs {needed} elements"),
            Self::NotRgb => write!(f, "the frame must have 3 channels"),
            Self::ZeroSize => write!(f, "sizes must be non-zero"),
            Self::InvalidLetterbox => {
                write!(f, "the letterbox's inner image does not fit its input")
            }
            Self::ScaleMap(e) => write!(f, "S channel: {e}"),
        }
    }
}

impl core::error::Error for TensorError {}

/// The letterbox from a camera image to a network input.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Letterbox {
    /// Network pixels per camera pixel.
    pub scale: f32,
    /// Left padding, network pixels.
    pub pad_x: u32,
    /// Top padding, network pixels.
    pub pad_y: u32,
    /// Width of the resized image inside the network input.
    pub inner_width: u32,
    /// Height of the resized image inside the network input.
    pub inner_height: u32,
    /// Network input width.
    pub width: u32,
    /// Network input height.
    pub height: u32,
}

impl Letterbox {
    /// The letterbox of a `camera_width × camera_height` image into `width × height`.
    pub fn new(
        camera_width: u32,
        camera_height: u32,
        width: u32,
        height: u32,
    ) -> Result<Self, TensorError> {
        if camera_width == 0 || camera_height == 0 || width == 0 || height == 0 {
            return Err(TensorError::ZeroSize);
        }
        let scale = (width as f32 / camera_width as f32).min(height as f32 / camera_height as f32);
        let inner_width = ((camera_width as f32 * scale + 0.5) as u32).clamp(1, width);
        let inner_height = ((camera_height as f32 * scale + 0.5) as u32).clamp(1, height);
        Ok(Self {
            scale,
            pad_x: (width - inner_width) / 2,
            pad_y: (height - inner_height) / 2,
            inner_width,
            inner_height,
            width,
            height,
        })
    }

    /// A network pixel's camera pixel (centres at integers in both).
    pub fn to_camera(&self, x: f32, y: f32) -> (f32, f32) {
        (
            (x - self.pad_x as f32 + 0.5) / self.scale - 0.5,
            (y - self.pad_y as f32 + 0.5) / self.scale - 0.5,
        )
    }

    /// A box `[x0, y0, x1, y1]` in network edge coordinates (pixel edges, as
    /// a detector predicts boxes) in camera edge coordinates.
    ///
    /// ```
    /// use pitchvision_core::tensor::Letterbox;
    /// // 1440×1088 into 416×320: scale 416/1440, 314 rows inside 3 of
    /// // padding at the top.
    /// let letterbox = Letterbox::new(1440, 1088, 416, 320).unwrap();
    /// let [x0, y0, x1, y1] = letterbox.box_to_camera([0.0, 3.0, 416.0, 317.0]);
    /// assert!(x0.abs() < 1e-3 && y0.abs() < 1e-3);
    /// assert!((x1 - 1440.0).abs() < 0.01 && (y1 - 314.0 * 1440.0 / 416.0).abs() < 0.01);
    /// ```
    pub fn box_to_camera(&self, [x0, y0, x1, y1]: [f32; 4]) -> [f32; 4] {
        let x = |x: f32| (x - self.pad_x as f32) / self.scale;
        let y = |y: f32| (y - self.pad_y as f32) / self.scale;
        [x(x0), y(y0), x(x1), y(y1)]
    }

    /// A box `[x0, y0, x1, y1]` in camera edge coordinates in network edge
    /// coordinates: the inverse of [`Self::box_to_camera`] (labels moved
    /// with a letterboxed frame).
    ///
    /// ```
    /// use pitchvision_core::tensor::Letterbox;
    /// // 640×480 into 416×320: scale 0.65, 312 rows inside 4 of padding.
    /// let letterbox = Letterbox::new(640, 480, 416, 320).unwrap();
    /// assert_eq!(letterbox.box_to_network([0.0, 0.0, 640.0, 480.0]), [0.0, 4.0, 416.0, 316.0]);
    /// ```
    pub fn box_to_network(&self, [x0, y0, x1, y1]: [f32; 4]) -> [f32; 4] {
        let x = |x: f32| x * self.scale + self.pad_x as f32;
        let y = |y: f32| y * self.scale + self.pad_y as f32;
        [x(x0), y(y0), x(x1), y(y1)]
    }

    /// Values in one plane of the network input, `width · height`, once the
    /// layout is checked: non-zero sizes, and the inner image with its
    /// padding inside the input.
    pub fn plane(&self) -> Result<usize, TensorError> {
        if self.width == 0 || self.height == 0 {
            return Err(TensorError::ZeroSize);
        }
        let fits =
            |pad: u32, inner: u32, size: u32| pad.checked_add(inner).is_some_and(|end| end <= size);
        if !fits(self.pad_x, self.inner_width, self.width)
            || !fits(self.pad_y, self.inner_height, self.height)
        {
            return Err(TensorError::InvalidLetterbox);
        }
        (self.width as usize)
            .checked_mul(self.height as usize)
            .ok_or(TensorError::InvalidLetterbox)
    }

    /// The same mapping for the scale grid (`camera = net · s + offset`).
    pub fn map_transform(&self) -> Result<MapTransform, TensorError> {
        let s = 1.0 / self.scale;
        let (offset_x, offset_y) = self.to_camera(0.0, 0.0);
        MapTransform::new(s, offset_x, offset_y).map_err(TensorError::ScaleMap)
    }
}

/// Source index and Q8 weight of the second neighbour for each output
/// position along one axis of the resized area.
fn axis_table(output: u32, input: u32, scale: f32, index: &mut [u32], weight: &mut [u16]) {
    for (o, (i, w)) in index
        .iter_mut()
        .zip(weight.iter_mut())
        .enumerate()
        .take(output as usize)
    {
        let source = ((o as f32 + 0.5) / scale - 0.5).clamp(0.0, (input - 1) as f32);
        let base = (source as u32).min(input - 1);
        let fraction = ((source - base as f32) * 256.0 + 0.5) as u16;
        // The last sample becomes full weight on the last pixel with its left
        // neighbour at zero weight (the same value), so every sample has a
        // right neighbour and the inner loop needs no clamp.
        (*i, *w) = if base + 1 == input && input > 1 {
            (base - 1, 256)
        } else {
            (base, fraction)
        };
    }
}

/// Scratch of [`letterbox_rgb`]: per-axis tables, at least `width` and
/// `height` entries of the network input.
pub struct LetterboxScratch<'a> {
    /// Source columns.
    pub columns: &'a mut [u32],
    /// Column weights, Q8.
    pub column_weights: &'a mut [u16],
    /// Source rows.
    pub rows: &'a mut [u32],
    /// Row weights, Q8.
    pub row_weights: &'a mut [u16],
    /// One camera row blended vertically, at least `3 · camera width` entries.
    pub blended: &'a mut [u16],
}

/// Writes the letterboxed frame as three planes (R, G, B) of `width · height`
/// values in 0..1 into the front of `out`.
pub fn letterbox_rgb<C: AsRef<[u8]>>(
    frame: &Image<C, u8>,
    order: ChannelOrder,
    letterbox: &Letterbox,
    scratch: LetterboxScratch<'_>,
    out: &mut [f32],
) -> Result<(), TensorError> {
    if frame.channels() != 3 {
        return Err(TensorError::NotRgb);
    }
    let plane = letterbox.plane()?;
    if out.len() < 3 * plane {
        return Err(TensorError::OutputTooSmall { needed: 3 * plane });
    }
    let (iw, ih) = (
        letterbox.inner_width as usize,
        letterbox.inner_height as usize,
    );
    let LetterboxScratch {
        columns,
        column_weights,
        rows,
        row_weights,
        blended,
    } = scratch;
    if columns.len() < iw || column_weights.len() < iw || rows.len() < ih || row_weights.len() < ih
    {
        return Err(TensorError::OutputTooSmall { needed: iw.max(ih) });
    }
    let row_values = 3 * frame.width() as usize;
    let Some(blended) = blended.get_mut(..row_values) else {
        return Err(TensorError::OutputTooSmall { needed: row_values });
    };
    axis_table(
        letterbox.inner_width,
        frame.width(),
        letterbox.scale,
        columns,
        column_weights,
    );
    axis_table(
        letterbox.inner_height,
        frame.height(),
        letterbox.scale,
        rows,
        row_weights,
    );
    // The padding only: the inner area is written below.
    let (width, pad_x, pad_y) = (
        letterbox.width as usize,
        letterbox.pad_x as usize,
        letterbox.pad_y as usize,
    );
    for channel in out[..3 * plane].chunks_exact_mut(plane) {
        for (y, row) in channel.chunks_exact_mut(width).enumerate() {
            if y < pad_y || y >= pad_y + ih {
                row.fill(PAD_VALUE);
            } else {
                row[..pad_x].fill(PAD_VALUE);
                row[pad_x + iw..].fill(PAD_VALUE);
            }
        }
    }
    let (red, green, blue) = match order {
        ChannelOrder::Rgb => (0, 1, 2),
        ChannelOrder::Bgr => (2, 1, 0),
    };
    let (red_plane, rest) = out.split_at_mut(plane);
    let (green_plane, rest) = rest.split_at_mut(plane);
    let blue_plane = &mut rest[..plane];
    // Q16 of 0..255 to 0..1.
    const UNIT: f32 = 1.0 / (65536.0 * 255.0);
    let last_row = frame.height() - 1;
    // One-pixel-wide frames have no right neighbour: their column table
    // points at pixel 0 with weight 0, and the neighbour read repeats it.
    let step = if frame.width() > 1 { 3 } else { 0 };
    // Separable: each output row first blends its two camera rows (every
    // value of the row, which vectorises; at most 255 · 256, so `u16`), then
    // each output pixel blends two of those. The same integer as blending
    // the four pixels at once, so the result is unchanged.
    for y in 0..ih {
        let (y0, wy) = (rows[y], row_weights[y]);
        let (top, bottom) = (frame.row(y0), frame.row((y0 + 1).min(last_row)));
        let wy0 = 256 - wy;
        for ((value, &t), &d) in blended.iter_mut().zip(top).zip(bottom) {
            *value = t as u16 * wy0 + d as u16 * wy;
        }
        let start =
            (y + letterbox.pad_y as usize) * letterbox.width as usize + letterbox.pad_x as usize;
        let outputs = red_plane[start..start + iw]
            .iter_mut()
            .zip(&mut green_plane[start..start + iw])
            .zip(&mut blue_plane[start..start + iw]);
        for ((&x0, &wx), ((r, g), b)) in
            columns[..iw].iter().zip(&column_weights[..iw]).zip(outputs)
        {
            let a = x0 as usize * 3;
            let Some(pair) = blended.get(a..a + step + 3) else {
                continue;
            };
            let (wx, wx0) = (wx as u32, 256 - wx as u32);
            let sample =
                |c: usize| (pair[c] as u32 * wx0 + pair[c + step] as u32 * wx) as f32 * UNIT;
            *r = sample(red);
            *g = sample(green);
            *b = sample(blue);
        }
    }
    Ok(())
}

/// Writes the S channel ([`s_channel_value`]) of a grid computed for this
/// letterbox (`grid.compute(…, width, height, letterbox.map_transform()…)`)
/// into `out` (`width · height` values); `scale_q16` is scratch of the same
/// size. `rays`, the [`RayTable`] of the letterbox's map, spares the refined
/// cells their undistortions ([`Evaluation::InterpolatedWithRays`]).
pub fn s_channel<const NODES: usize>(
    grid: &ScaleGrid<NODES>,
    letterbox: &Letterbox,
    rays: Option<&RayTable<&[Vec2]>>,
    scale_q16: &mut [u32],
    out: &mut [f32],
) -> Result<(), TensorError> {
    let plane = letterbox.plane()?;
    if out.len() < plane || scale_q16.len() < plane {
        return Err(TensorError::OutputTooSmall { needed: plane });
    }
    let mut image = Image::new(&mut scale_q16[..plane], letterbox.width, letterbox.height)
        .map_err(|_| TensorError::ZeroSize)?;
    let evaluation = match rays {
        Some(rays) => Evaluation::InterpolatedWithRays(rays),
        None => Evaluation::Interpolated,
    };
    grid.fill(&mut image, evaluation)
        .map_err(TensorError::ScaleMap)?;
    for (value, raw) in out[..plane].iter_mut().zip(scale_q16.iter()) {
        *value = s_channel_value(*raw);
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use std::vec;

    use super::*;

    /// The letterboxed planes and the axis tables (columns, their weights,
    /// rows, their weights).
    struct Resampled {
        out: std::vec::Vec<f32>,
        columns: std::vec::Vec<u32>,
        column_weights: std::vec::Vec<u16>,
        rows: std::vec::Vec<u32>,
        row_weights: std::vec::Vec<u16>,
    }

    fn resample(image: &Image<&[u8], u8>, order: ChannelOrder, l: &Letterbox) -> Resampled {
        let (w, h) = (l.width as usize, l.height as usize);
        let mut r = Resampled {
            out: vec![0f32; 3 * w * h],
            columns: vec![0; w],
            column_weights: vec![0; w],
            rows: vec![0; h],
            row_weights: vec![0; h],
        };
        let mut blended = vec![0u16; 3 * image.width() as usize];
        let scratch = LetterboxScratch {
            columns: &mut r.columns,
            column_weights: &mut r.column_weights,
            rows: &mut r.rows,
            row_weights: &mut r.row_weights,
            blended: &mut blended,
        };
        letterbox_rgb(image, order, l, scratch, &mut r.out).unwrap();
        r
    }

    #[test]
    fn letterbox_geometry() {
        let l = Letterbox::new(1440, 1088, 416, 320).unwrap();
        // 416/1440 = 0.2889 < 320/1088 = 0.2941: width-limited.
        assert_eq!((l.inner_width, l.inner_height), (416, 314));
        assert_eq!((l.pad_x, l.pad_y), (0, 3));
        let (u, v) = l.to_camera(207.5, 159.5);
        // The inner height rounds 314.3 down to 314: centred within a pixel.
        assert!(
            (u - 719.5).abs() < 1e-3 && (v - 543.5).abs() < 0.6,
            "{u} {v}"
        );
    }

    #[test]
    fn hand_built_letterboxes_that_do_not_fit_are_errors() {
        let frame = vec![200u8; 40 * 30 * 3];
        let image = Image::with_layout(&frame[..], 40, 30, 3, 120).unwrap();
        let good = Letterbox::new(40, 30, 16, 16).unwrap();
        let cases = [
            (
                Letterbox { pad_x: 1, ..good },
                TensorError::InvalidLetterbox,
            ),
            (
                Letterbox {
                    inner_height: 17,
                    ..good
                },
                TensorError::InvalidLetterbox,
            ),
            (
                Letterbox {
                    pad_y: u32::MAX,
                    ..good
                },
                TensorError::InvalidLetterbox,
            ),
            (Letterbox { width: 0, ..good }, TensorError::ZeroSize),
        ];
        for (letterbox, error) in cases {
            let (mut columns, mut column_weights) = (vec![0; 16], vec![0; 16]);
            let (mut rows, mut row_weights) = (vec![0; 16], vec![0; 16]);
            let mut blended = vec![0u16; 3 * 40];
            let scratch = LetterboxScratch {
                columns: &mut columns,
                column_weights: &mut column_weights,
                rows: &mut rows,
                row_weights: &mut row_weights,
                blended: &mut blended,
            };
            let mut out = vec![0f32; 3 * 16 * 16];
            let result = letterbox_rgb(&image, ChannelOrder::Rgb, &letterbox, scratch, &mut out);
            assert_eq!(result, Err(error), "{letterbox:?}");
            assert_eq!(letterbox.plane(), Err(error));
        }
        assert_eq!(good.plane(), Ok(256));
    }

    #[test]
    fn uniform_frames_stay_uniform_and_padding_is_grey() {
        let frame = vec![200u8; 40 * 30 * 3];
        let image = Image::with_layout(&frame[..], 40, 30, 3, 120).unwrap();
        let l = Letterbox::new(40, 30, 16, 16).unwrap();
        let out = resample(&image, ChannelOrder::Rgb, &l).out;
        assert_eq!((l.inner_width, l.inner_height, l.pad_y), (16, 12, 2));
        assert!((out[0] - PAD_VALUE).abs() < 1e-6);
        assert!((out[3 * 16 + 5] - 200.0 / 255.0).abs() < 1e-5);
    }

    #[test]
    fn separable_blend_equals_the_four_pixel_blend() {
        // Random bytes, an odd size, both byte orders: each output is the
        // integer blend of its four camera pixels with the Q8 weights of the
        // axis tables, bit for bit.
        let (w, h) = (53u32, 41u32);
        let mut seed = 7u32;
        let frame: std::vec::Vec<u8> = (0..w * h * 3)
            .map(|_| {
                seed = seed.wrapping_mul(1_103_515_245).wrapping_add(12_345);
                (seed >> 16) as u8
            })
            .collect();
        let image = Image::with_layout(&frame[..], w, h, 3, (w * 3) as usize).unwrap();
        let l = Letterbox::new(w, h, 24, 20).unwrap();
        for order in [ChannelOrder::Rgb, ChannelOrder::Bgr] {
            let Resampled {
                out,
                columns: c,
                column_weights: cw,
                rows: r,
                row_weights: rw,
            } = resample(&image, order, &l);
            let channels = match order {
                ChannelOrder::Rgb => [0, 1, 2],
                ChannelOrder::Bgr => [2, 1, 0],
            };
            let at = |x: u32, y: u32, k: usize| frame[((y * w + x) * 3) as usize + k] as u32;
            for y in 0..l.inner_height {
                for x in 0..l.inner_width {
                    let (x0, wx) = (c[x as usize], cw[x as usize] as u32);
                    let (y0, wy) = (r[y as usize], rw[y as usize] as u32);
                    let (x1, y1) = ((x0 + 1).min(w - 1), (y0 + 1).min(h - 1));
                    let index = ((y + l.pad_y) * 24 + x + l.pad_x) as usize;
                    for (plane, &k) in channels.iter().enumerate() {
                        let upper = at(x0, y0, k) * (256 - wx) + at(x1, y0, k) * wx;
                        let lower = at(x0, y1, k) * (256 - wx) + at(x1, y1, k) * wx;
                        let expected =
                            (upper * (256 - wy) + lower * wy) as f32 * (1.0 / (65536.0 * 255.0));
                        assert_eq!(out[plane * 480 + index], expected, "({x}, {y}) {plane}");
                    }
                }
            }
        }
    }

    #[test]
    fn bilinear_resampling_matches_a_float_reference() {
        // A gradient frame; each output equals the float bilinear sample
        // within the Q8 weight rounding (1/512 of the step).
        let (w, h) = (37u32, 23u32);
        let frame: std::vec::Vec<u8> = (0..w * h * 3)
            .map(|i| ((i / 3 % w) * 5 + (i / 3 / w) * 2) as u8)
            .collect();
        let image = Image::with_layout(&frame[..], w, h, 3, (w * 3) as usize).unwrap();
        let l = Letterbox::new(w, h, 20, 20).unwrap();
        let out = resample(&image, ChannelOrder::Rgb, &l).out;
        for y in 0..l.inner_height {
            for x in 0..l.inner_width {
                let (u, v) = l.to_camera((x + l.pad_x) as f32, (y + l.pad_y) as f32);
                let (u, v) = (u.clamp(0.0, (w - 1) as f32), v.clamp(0.0, (h - 1) as f32));
                let expected = (u * 5.0 + v * 2.0) / 255.0;
                let got = out[((y + l.pad_y) * 20 + x + l.pad_x) as usize];
                assert!(
                    (got - expected).abs() < 0.05 / 255.0,
                    "({x}, {y}): {got} vs {expected}"
                );
            }
        }
    }
}
