//! Precision–recall curves as PNG: recall on x, precision on y, both 0 to 1
//! with grid lines every 0.1 (every 0.5 darker); one colour per class (ball
//! red, goal post blue, robot green, further classes grey), a small colour
//! key at the top right in class order. The curves are the raw precision
//! after each detection in score order (not the envelope).

use std::path::Path;

use super::metrics::Curve;
use crate::image_file::{rgb_image, save_rgb_image};
use crate::overlay::line;

const WIDTH: u32 = 480;
const HEIGHT: u32 = 400;
const MARGIN: i64 = 30;
const COLOURS: [[u8; 3]; 3] = [[220, 50, 40], [40, 80, 220], [30, 150, 60]];

fn colour(class: usize) -> [u8; 3] {
    COLOURS.get(class).copied().unwrap_or([120, 120, 120])
}

/// Writes the curves (one per class, in class order) to `path`.
pub fn write_pr_curves(curves: &[Curve], path: &Path) -> anyhow::Result<()> {
    let mut frame = rgb_image(vec![255; (WIDTH * HEIGHT * 3) as usize], WIDTH, HEIGHT)?;
    let (w, h) = (WIDTH as i64 - 2 * MARGIN, HEIGHT as i64 - 2 * MARGIN);
    let to_pixel = |recall: f64, precision: f64| {
        (
            MARGIN + (recall.clamp(0.0, 1.0) * w as f64).round() as i64,
            MARGIN + h - (precision.clamp(0.0, 1.0) * h as f64).round() as i64,
        )
    };
    for step in 0..=10 {
        let shade = if step % 5 == 0 { 150 } else { 225 };
        let t = step as f64 / 10.0;
        line(&mut frame, to_pixel(t, 0.0), to_pixel(t, 1.0), [shade; 3]);
        line(&mut frame, to_pixel(0.0, t), to_pixel(1.0, t), [shade; 3]);
    }
    for (class, curve) in curves.iter().enumerate() {
        let mut previous = None;
        for (&recall, &precision) in curve.recall.iter().zip(&curve.precision) {
            let point = to_pixel(recall, precision);
            line(&mut frame, previous.unwrap_or(point), point, colour(class));
            previous = Some(point);
        }
        // Key: a filled square per class.
        let x0 = WIDTH as i64 - MARGIN - 14 * (curves.len() as i64 - class as i64);
        for dy in 0..10 {
            line(
                &mut frame,
                (x0, MARGIN / 2 - 5 + dy),
                (x0 + 9, MARGIN / 2 - 5 + dy),
                colour(class),
            );
        }
    }
    save_rgb_image(path, &frame)
}
