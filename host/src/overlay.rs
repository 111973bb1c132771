//! The debug overlay in the style of the paper's figures: walkable field
//! tinted green, cluster boundaries in yellow, rays from the robot to each
//! obstacle point in red (orange for shadow points), each object's nearest
//! point a white cross. Drawing only; the pixels it reads were computed by
//! the core.

use pitchvision_core::{CameraGeometry, Pixel, Point2};

use crate::image_file::RgbImage;
use crate::obstacles::HostObstacles;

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
                    blend(&mut out.as_mut_slice()[i..i + 3], [0, 255, 0], 0.35);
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
                out.as_mut_slice()[i..i + 3].copy_from_slice(&[255, 230, 0]);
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
            [255, 150, 0]
        } else {
            [230, 20, 20]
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
        line(&mut out, (x - 6, y - 6), (x + 6, y + 6), [255, 255, 255]);
        line(&mut out, (x - 6, y + 6), (x + 6, y - 6), [255, 255, 255]);
    }
    out
}

/// Draws detection boxes (ball red, goal post yellow, robot blue, others
/// white) onto an overlay.
pub fn draw_detections(frame: &mut RgbImage, detections: &[crate::detector::Detection]) {
    for d in detections {
        let colour = match d.class.as_str() {
            "ball" => [255, 40, 40],
            "goalpost" => [255, 230, 0],
            "robot" => [40, 120, 255],
            _ => [255, 255, 255],
        };
        let [x0, y0, x1, y1] = d.bbox.map(|v| v.round() as i64);
        for (a, b) in [
            ((x0, y0), (x1, y0)),
            ((x1, y0), (x1, y1)),
            ((x1, y1), (x0, y1)),
            ((x0, y1), (x0, y0)),
        ] {
            line(frame, a, b, colour);
        }
    }
}
