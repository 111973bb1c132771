//! The debug overlay in the style of the paper's figures: walkable field
//! tinted green, cluster boundaries in yellow, rays from the robot to each
//! obstacle point in red (orange for shadow points), each object's nearest
//! point a white cross; detections as boxes labelled with class and score
//! in a colour per class; a legend in the top-left corner ([`colours`]). Drawing only; the pixels it reads were computed by
//! the core.

use pitchvision_core::{CameraGeometry, Pixel, Point2};

use font8x8::UnicodeFonts;

use crate::image_file::RgbImage;
use crate::obstacles::HostObstacles;

/// The overlay's colours, one per meaning.
pub mod colours {
    /// Walkable field (blended).
    pub const WALKABLE: [u8; 3] = [0, 255, 0];
    /// Cluster outlines.
    pub const OUTLINE: [u8; 3] = [255, 230, 0];
    /// Rays to obstacle points.
    pub const RAY: [u8; 3] = [230, 20, 20];
    /// Rays to shadow points.
    pub const SHADOW: [u8; 3] = [255, 150, 0];
    /// Each object's nearest point.
    pub const NEAREST: [u8; 3] = [255, 255, 255];
    /// Ball boxes.
    pub const BALL: [u8; 3] = [0, 220, 255];
    /// Goal-post boxes.
    pub const GOALPOST: [u8; 3] = [70, 110, 255];
    /// Robot boxes.
    pub const ROBOT: [u8; 3] = [230, 60, 230];
    /// Boxes of other classes.
    pub const OTHER: [u8; 3] = [200, 200, 200];
}

/// Writes `text` in the 8×8 bitmap font of `font8x8` with its top-left
/// corner at `(x, y)`, on a black background, clipped to the frame.
fn text(frame: &mut RgbImage, x: i64, y: i64, text: &str, colour: [u8; 3]) {
    let (width, height) = (frame.width() as i64, frame.height() as i64);
    for (k, c) in text.chars().enumerate() {
        let glyph = font8x8::BASIC_FONTS.get(c).unwrap_or([0; 8]);
        for (row, bits) in glyph.iter().enumerate() {
            for column in 0..8 {
                let (px, py) = (x + 8 * k as i64 + column, y + row as i64);
                if px < 0 || py < 0 || px >= width || py >= height {
                    continue;
                }
                let i = (py as usize * width as usize + px as usize) * 3;
                let on = bits >> column & 1 == 1;
                frame.as_mut_slice()[i..i + 3].copy_from_slice(if on {
                    &colour
                } else {
                    &[0, 0, 0]
                });
            }
        }
    }
}

/// A legend line at row `y`: a colour swatch and a name per entry.
fn legend(frame: &mut RgbImage, y: i64, entries: &[([u8; 3], &str)]) {
    let mut x = 2;
    for (colour, name) in entries {
        // The swatch: a filled 8×8 square.
        for dy in 0..8 {
            line(frame, (x, y + dy), (x + 7, y + dy), *colour);
        }
        text(frame, x + 10, y, name, [255, 255, 255]);
        x += 10 + 8 * name.chars().count() as i64 + 12;
    }
}

fn blend(pixel: &mut [u8], colour: [u8; 3], alpha: f32) {
    for (c, target) in pixel.iter_mut().zip(colour) {
        *c = (*c as f32 * (1.0 - alpha) + target as f32 * alpha).round() as u8;
    }
}

/// Draws a one-pixel line (Bresenham), clipped to the frame.
pub(crate) fn line(frame: &mut RgbImage, from: (i64, i64), to: (i64, i64), colour: [u8; 3]) {
    let (mut x, mut y) = from;
    let (dx, dy) = ((to.0 - x).abs(), -(to.1 - y).abs());
    let (sx, sy) = (if x < to.0 { 1 } else { -1 }, if y < to.1 { 1 } else { -1 });
    let mut error = dx + dy;
    loop {
        if x >= 0 && y >= 0 && (x as u32) < frame.width() && (y as u32) < frame.height() {
            let i = (y as usize * frame.width() as usize + x as usize) * 3;
            frame.as_mut_slice()[i..i + 3].copy_from_slice(&colour);
        }
        if (x, y) == to {
            break;
        }
        let twice = 2 * error;
        if twice >= dy {
            error += dy;
            x += sx;
        }
        if twice <= dx {
            error += dx;
            y += sy;
        }
    }
}

/// Draws the overlay onto a copy of `frame`.
pub fn draw(
    frame: &RgbImage,
    geometry: &CameraGeometry,
    labels: &[u16],
    obstacles: &HostObstacles,
) -> RgbImage {
    let (width, height) = (frame.width() as usize, frame.height() as usize);
    let mut out = frame.clone();
    let label = |x: usize, y: usize| labels.get(y * width + x).copied().unwrap_or(0);
    for y in 0..height {
        for x in 0..width {
            let here = label(x, y);
            let i = (y * width + x) * 3;
            if here == 0 {
                let pixel: Point2<Pixel> = Point2::new(x as f32, y as f32);
                if geometry.sees_ground(pixel) {
                    blend(&mut out.as_mut_slice()[i..i + 3], colours::WALKABLE, 0.35);
                }
                continue;
            }
            let edge = x == 0
                || y == 0
                || x + 1 == width
                || y + 1 == height
                || label(x - 1, y) != here
                || label(x + 1, y) != here
                || label(x, y - 1) != here
                || label(x, y + 1) != here;
            if edge {
                out.as_mut_slice()[i..i + 3].copy_from_slice(&colours::OUTLINE);
            }
        }
    }
    // The robot stands below the image: rays start at the bottom centre.
    let origin = (width as i64 / 2, height as i64 - 1);
    // Shadow points (behind an overhang) in orange, the others in red.
    for point in &obstacles.points {
        let target = (
            point.pixel.x().round() as i64,
            point.pixel.y().round() as i64,
        );
        let colour = if point.shadow {
            colours::SHADOW
        } else {
            colours::RAY
        };
        line(&mut out, origin, target, colour);
    }
    // Each object's nearest point: a white cross.
    for object in &obstacles.objects {
        let Some(point) = obstacles
            .points
            .iter()
            .find(|p| p.cluster == object.cluster && p.ground == object.nearest)
        else {
            continue;
        };
        let (x, y) = (
            point.pixel.x().round() as i64,
            point.pixel.y().round() as i64,
        );
        line(&mut out, (x - 6, y - 6), (x + 6, y + 6), colours::NEAREST);
        line(&mut out, (x - 6, y + 6), (x + 6, y - 6), colours::NEAREST);
    }
    legend(
        &mut out,
        2,
        &[
            (colours::WALKABLE, "walkable"),
            (colours::OUTLINE, "cluster"),
            (colours::RAY, "obstacle"),
            (colours::SHADOW, "shadow"),
            (colours::NEAREST, "nearest"),
        ],
    );
    out
}

/// Draws detection boxes, each with its class and score, in a colour per
/// class, and a legend line of the classes under the obstacle legend.
pub fn draw_detections(frame: &mut RgbImage, detections: &[crate::detector::Detection]) {
    let colour_of = |class: &str| match class {
        "ball" => colours::BALL,
        "goalpost" => colours::GOALPOST,
        "robot" => colours::ROBOT,
        _ => colours::OTHER,
    };
    for d in detections {
        let colour = colour_of(&d.class);
        let [x0, y0, x1, y1] = d.bbox.map(|v| v.round() as i64);
        for (a, b) in [
            ((x0, y0), (x1, y0)),
            ((x1, y0), (x1, y1)),
            ((x1, y1), (x0, y1)),
            ((x0, y1), (x0, y0)),
        ] {
            line(frame, a, b, colour);
        }
        // The label above the box, or inside it at the top of the frame.
        let label_y = if y0 >= 10 { y0 - 9 } else { y0 + 1 };
        text(
            frame,
            x0,
            label_y,
            &format!("{} {:.2}", d.class, d.score),
            colour,
        );
    }
    legend(
        frame,
        12,
        &[
            (colours::BALL, "ball"),
            (colours::GOALPOST, "goalpost"),
            (colours::ROBOT, "robot"),
        ],
    );
}
