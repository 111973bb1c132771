//! The debug overlay in the style of the paper's figures: walkable field
//! tinted green, cluster boundaries in yellow, rays from the robot to each
//! obstacle point in red (orange for shadow points), each object's nearest
//! point a white cross; detections as boxes labelled with class and score
//! in a colour per class; a legend in the top-left corner ([`colours`]).
//! Drawing only (through [`crate::canvas`]); the pixels it reads were
//! computed by the core.

use pitchvision_core::{CameraGeometry, Pixel, Point2};

use crate::canvas::{Canvas, CHAR_SIZE};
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

/// A legend line at row `y`: a colour swatch and a name per entry.
fn legend(canvas: &mut Canvas<'_>, y: i32, entries: &[([u8; 3], &str)]) {
    let mut x = 2;
    for (colour, name) in entries {
        canvas.fill((x, y), (CHAR_SIZE.1 as u32, CHAR_SIZE.1 as u32), *colour);
        let end = canvas.text(
            (x + CHAR_SIZE.1 + 2, y),
            name,
            [255, 255, 255],
            Some([0, 0, 0]),
        );
        x = end + 10;
    }
}

fn blend(pixel: &mut [u8], colour: [u8; 3], alpha: f32) {
    for (c, target) in pixel.iter_mut().zip(colour) {
        *c = (*c as f32 * (1.0 - alpha) + target as f32 * alpha).round() as u8;
    }
}

/// A pixel position rounded to the canvas grid (saturating far off-frame).
fn at(pixel: Point2<Pixel>) -> (i32, i32) {
    (pixel.x().round() as i32, pixel.y().round() as i32)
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
    let mut canvas = Canvas::new(&mut out);
    // The robot stands below the image: rays start at the bottom centre.
    let origin = (width as i32 / 2, height as i32 - 1);
    // Shadow points (behind an overhang) in orange, the others in red.
    for point in &obstacles.points {
        let colour = if point.shadow {
            colours::SHADOW
        } else {
            colours::RAY
        };
        canvas.line(origin, at(point.pixel), colour);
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
        let (x, y) = at(point.pixel);
        canvas.line((x - 6, y - 6), (x + 6, y + 6), colours::NEAREST);
        canvas.line((x - 6, y + 6), (x + 6, y - 6), colours::NEAREST);
    }
    legend(
        &mut canvas,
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
    let mut canvas = Canvas::new(frame);
    for d in detections {
        let colour = colour_of(&d.class);
        let [x0, y0, x1, y1] = d.bbox.map(|v| v.round() as i32);
        canvas.rectangle((x0, y0), (x1, y1), colour, 1);
        // The label above the box, or inside it at the top of the frame.
        let label_y = if y0 > CHAR_SIZE.1 {
            y0 - CHAR_SIZE.1 - 1
        } else {
            y0 + 1
        };
        canvas.text(
            (x0, label_y),
            &format!("{} {:.2}", d.class, d.score),
            colour,
            Some([0, 0, 0]),
        );
    }
    legend(
        &mut canvas,
        2 + CHAR_SIZE.1 + 2,
        &[
            (colours::BALL, "ball"),
            (colours::GOALPOST, "goalpost"),
            (colours::ROBOT, "robot"),
        ],
    );
}
