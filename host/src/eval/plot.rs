//! Precision–recall plots as PNG, one per IoU threshold: recall on x and
//! precision on y, both 0 to 1, with ticks and numbers every 0.1 and grid
//! lines; both axes labelled, the IoU in the title, and a key naming each
//! class with its AP at that threshold. One colour per class (ball red,
//! goal post blue, robot green, further classes grey). The curves are the
//! raw precision after each detection in score order (not the envelope
//! whose area is the AP). Drawn through [`crate::canvas`].

use std::path::Path;

use super::metrics::{all_point_ap, Curve};
use crate::canvas::{Canvas, CHAR_SIZE};
use crate::image_file::{rgb_image, save_rgb_image};

const WIDTH: u32 = 640;
const HEIGHT: u32 = 440;
/// The plot area: left, top, right and bottom edges, pixels.
const LEFT: i32 = 56;
const TOP: i32 = 34;
const RIGHT: i32 = 456;
const BOTTOM: i32 = 394;
const COLOURS: [[u8; 3]; 3] = [[220, 50, 40], [40, 80, 220], [30, 150, 60]];
const INK: [u8; 3] = [0, 0, 0];

fn colour(class: usize) -> [u8; 3] {
    COLOURS.get(class).copied().unwrap_or([120, 120, 120])
}

/// One class's curve and name.
pub struct ClassCurve<'a> {
    /// The class name.
    pub name: &'a str,
    /// Its precision–recall curve.
    pub curve: &'a Curve,
}

/// Writes the curves (in class order) at IoU `iou` to `path`; the key gives
/// each class's all-point AP.
pub fn write_pr_curves(classes: &[ClassCurve<'_>], iou: f64, path: &Path) -> anyhow::Result<()> {
    let mut image = rgb_image(vec![255; (WIDTH * HEIGHT * 3) as usize], WIDTH, HEIGHT)?;
    let mut canvas = Canvas::new(&mut image);
    let (w, h) = (f64::from(RIGHT - LEFT), f64::from(BOTTOM - TOP));
    let to_pixel = |recall: f64, precision: f64| {
        (
            LEFT + (recall.clamp(0.0, 1.0) * w).round() as i32,
            BOTTOM - (precision.clamp(0.0, 1.0) * h).round() as i32,
        )
    };
    // Grid, ticks and tick numbers.
    for step in 0..=10 {
        let t = f64::from(step) / 10.0;
        let shade = if step % 5 == 0 { [190; 3] } else { [232; 3] };
        let (x, _) = to_pixel(t, 0.0);
        let (_, y) = to_pixel(0.0, t);
        canvas.line((x, TOP), (x, BOTTOM), shade);
        canvas.line((LEFT, y), (RIGHT, y), shade);
        canvas.line((x, BOTTOM), (x, BOTTOM + 4), INK);
        canvas.line((LEFT - 4, y), (LEFT, y), INK);
        let number = format!("{t:.1}");
        let half = CHAR_SIZE.0 * number.len() as i32 / 2;
        canvas.text((x - half, BOTTOM + 7), &number, INK, None);
        canvas.text(
            (LEFT - 7 - 2 * half, y - CHAR_SIZE.1 / 2),
            &number,
            INK,
            None,
        );
    }
    canvas.rectangle((LEFT, TOP), (RIGHT, BOTTOM), INK, 1);
    // Axis labels and title.
    let centre = |text: &str, middle: i32| middle - CHAR_SIZE.0 * text.len() as i32 / 2;
    canvas.text(
        (centre("recall", (LEFT + RIGHT) / 2), BOTTOM + 22),
        "recall",
        INK,
        None,
    );
    canvas.text((4, TOP - 16), "precision", INK, None);
    let title = format!("precision-recall at IoU {iou:.2}");
    canvas.text((centre(&title, (LEFT + RIGHT) / 2), 6), &title, INK, None);
    // Curves and key.
    canvas.text((RIGHT + 40, TOP), &format!("{:<9}AP", "class"), INK, None);
    for (class, ClassCurve { name, curve }) in classes.iter().enumerate() {
        let mut previous = None;
        for (&recall, &precision) in curve.recall.iter().zip(&curve.precision) {
            let point = to_pixel(recall, precision);
            canvas.line(previous.unwrap_or(point), point, colour(class));
            previous = Some(point);
        }
        let y = TOP + (class as i32 + 1) * (CHAR_SIZE.1 + 6);
        canvas.fill((RIGHT + 16, y), (18, 6), colour(class));
        let ap = all_point_ap(curve);
        canvas.text((RIGHT + 40, y - 2), &format!("{name:<9}{ap:.3}"), INK, None);
    }
    Ok(save_rgb_image(path, &image)?)
}
