//! The obstacle detector's stage images of one frame, to look at: the green
//! mask as the frame's filter made it, the opened mask, the distance map,
//! the survivors of the line-width threshold, the clusters and the field
//! model's cells. `obstacles --dump-stages` writes them as files and the
//! live view (`run --view`) serves them.

use pitchvision_core::obstacle::stages::distance::UNITS_PER_PX;
use pitchvision_core::obstacle::stages::field_model::{green_mask_with_model, FieldModel};
use pitchvision_core::obstacle::{ObstacleConfig, ObstacleError};
use pitchvision_core::Image;

use crate::image_file::{rgb_image, ImageFileError, RgbImage};
use crate::obstacles::HostObstacles;

/// The stages, by the names the files and the view's URLs use.
pub const STAGES: [&str; 6] = [
    "green",
    "field_model",
    "opened",
    "distance",
    "survivors",
    "clusters",
];

/// The green mask as this frame's filter made it (255 green): in `[green]
/// mode = "auto"` with the thresholds the frame estimated and its field
/// model, not the configured thresholds.
pub fn green(
    frame: &RgbImage,
    found: &HostObstacles,
    model: Option<&FieldModel<'_>>,
    config: &ObstacleConfig,
) -> Result<Vec<u8>, ObstacleError> {
    let (width, height) = (frame.width(), frame.height());
    let mut green = vec![0u8; width as usize * height as usize];
    let model = model.filter(|_| found.field_model.is_some());
    green_mask_with_model(
        &frame.view(),
        &found.green.thresholds,
        model,
        config.channel_order,
        &mut Image::new(&mut green[..], width, height)?,
    )?;
    Ok(green)
}

/// The field model's cells, 255 where field (`width × height`).
pub fn field_cells(
    model: &FieldModel<'_>,
    width: u32,
    height: u32,
) -> Result<Vec<u8>, ObstacleError> {
    let mut cells = vec![0u8; width as usize * height as usize];
    model.draw_cells(&mut Image::new(&mut cells[..], width, height)?);
    Ok(cells)
}

/// The distance to green in pixels; NaN above the band the detector
/// processed (rows from `band_start_row` on), infinity where it saw no
/// green at all.
pub fn distance_px(distance: &[u16], width: u32, band_start_row: u32) -> Vec<f32> {
    let band_start = band_start_row as usize * width as usize;
    distance
        .iter()
        .enumerate()
        .map(|(i, d)| {
            if i < band_start {
                f32::NAN
            } else if *d == u16::MAX {
                f32::INFINITY
            } else {
                *d as f32 / UNITS_PER_PX as f32
            }
        })
        .collect()
}

/// [`distance_px`] to look at: four grey levels a pixel, white from 64 px,
/// black above the band.
pub fn distance_grey(distance_px: &[f32]) -> Vec<u8> {
    distance_px
        .iter()
        .map(|d| {
            if d.is_nan() {
                0
            } else {
                (4.0 * d).round().min(255.0) as u8
            }
        })
        .collect()
}

/// 255 where a pixel survived the line-width threshold (it has a label).
pub fn survivors(labels: &[u16]) -> Vec<u8> {
    labels
        .iter()
        .map(|l| if *l != 0 { 255 } else { 0 })
        .collect()
}

/// Each cluster in a colour of its own (hashed from its label), black
/// elsewhere.
pub fn clusters(labels: &[u16], width: u32, height: u32) -> Result<RgbImage, ImageFileError> {
    let mut data = Vec::with_capacity(labels.len() * 3);
    for &label in labels {
        if label == 0 {
            data.extend_from_slice(&[0, 0, 0]);
        } else {
            // A multiplicative hash spreads neighbouring labels apart; the
            // floor of 64 keeps every cluster visible on black.
            let hash = (label as u32).wrapping_mul(0x9E37_79B1);
            data.extend_from_slice(&[
                64 | (hash >> 24) as u8,
                64 | (hash >> 16) as u8,
                64 | (hash >> 8) as u8,
            ]);
        }
    }
    rgb_image(data, width, height)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn distances_are_pixels_with_nan_above_the_band() {
        let d = distance_px(&[7, 5, 10, u16::MAX], 2, 1);
        assert!(d[0].is_nan() && d[1].is_nan());
        assert_eq!(d[2], 2.0);
        assert!(d[3].is_infinite());
        assert_eq!(distance_grey(&d), [0, 0, 8, 255]);
    }

    #[test]
    fn clusters_get_distinct_visible_colours() {
        let image = clusters(&[0, 1, 2, 1], 2, 2).unwrap();
        let px = |i: usize| &image.as_slice()[3 * i..3 * i + 3];
        assert_eq!(px(0), [0, 0, 0]);
        assert_eq!(px(1), px(3));
        assert_ne!(px(1), px(2));
        assert!(px(1).iter().all(|&c| c >= 64) && px(2).iter().all(|&c| c >= 64));
    }
}
