//! Measures the interpolated S and L maps against the exact per-pixel
//! computation over poses across the humanoid range, and prints the README's
//! accuracy table (markdown).
//!
//! `cargo run --release --example scale_accuracy`
//!
//! Poses: height 0.35, 0.55, 0.9 m × pitch 0, 20, 40, 60, 80° × roll −10, 0,
//! 10° (yaw does not change the maps). Error: |interpolated − exact| / exact
//! per pixel, where the interpolated value is the delivered fixed-point one
//! (so quantisation is included) and the exact one is f32 at that pixel.
//! The main columns cover pixels whose ground point is within 20 m of the
//! camera (twice the field's diagonal); "all ground" adds every pixel below
//! the horizon, out to kilometres, where S falls under the Q16.16 step. L is
//! measured where L ≥ 0.5 px (below that the Q10.6 step of 1/64 px alone is
//! over 3 %).

use pitchvision_core::scale_map::{line_width_px, scale_px_per_m};
use pitchvision_core::{
    CameraGeometry, CameraModel, Distortion, Evaluation, Image, MapTransform, Point2, ScaleGrid,
    ScaleGridConfig,
};
use pitchvision_testkit::{camera, pose_deg};

/// Pixels farther than this on the ground are outside the main columns.
const NEAR_M: f32 = 20.0;

struct Summary {
    scale_errors: Vec<f32>,
    far_scale_error: f32,
    line_errors: Vec<f32>,
    mismatches: usize,
    ground_pixels: usize,
    refined_cells: u32,
    cells: u32,
}

fn percentile(values: &mut [f32], fraction: f64) -> f32 {
    if values.is_empty() {
        return f32::NAN;
    }
    let index = ((values.len() - 1) as f64 * fraction) as usize;
    *values.select_nth_unstable_by(index, f32::total_cmp).1
}

fn measure(model: CameraModel) -> Summary {
    let i = *model.intrinsics();
    let pixels = (i.width * i.height) as usize;
    let mut summary = Summary {
        scale_errors: Vec::new(),
        far_scale_error: 0.0,
        line_errors: Vec::new(),
        mismatches: 0,
        ground_pixels: 0,
        refined_cells: 0,
        cells: 0,
    };
    let (mut scale, mut line) = (vec![0u32; pixels], vec![0u16; pixels]);
    let mut grid: Box<ScaleGrid<2048>> = Box::default();
    for height in [0.35, 0.55, 0.9] {
        for pitch in [0.0, 20.0, 40.0, 60.0, 80.0] {
            for roll in [-10.0, 0.0, 10.0] {
                let geometry = CameraGeometry::new(model, pose_deg(height, 0.0, pitch, roll));
                grid.compute(
                    &geometry,
                    i.width,
                    i.height,
                    MapTransform::IDENTITY,
                    ScaleGridConfig::default(),
                )
                .expect("grid");
                let counts = grid.cell_counts();
                summary.refined_cells += counts.refined;
                summary.cells += counts.plain + counts.refined + counts.sky;
                grid.fill(
                    &mut (
                        Image::new(&mut scale[..], i.width, i.height).unwrap(),
                        Image::new(&mut line[..], i.width, i.height).unwrap(),
                    ),
                    Evaluation::Interpolated,
                )
                .expect("fill");
                for y in 0..i.height {
                    for x in 0..i.width {
                        let index = (y * i.width + x) as usize;
                        let delivered = (scale_px_per_m(scale[index]), line_width_px(line[index]));
                        let exact = grid.exact_at(x, y);
                        summary.ground_pixels += exact.is_some() as usize;
                        match (exact, delivered) {
                            (Some((s, l)), (Some(si), Some(li))) => {
                                let error = (si - s).abs() / s;
                                summary.far_scale_error = summary.far_scale_error.max(error);
                                let ground =
                                    geometry.pixel_to_ground(Point2::new(x as f32, y as f32));
                                if ground.map_or(true, |g| g.coords.truncate().length() > NEAR_M) {
                                    continue;
                                }
                                summary.scale_errors.push(error);
                                if l >= 0.5 {
                                    summary.line_errors.push((li - l).abs() / l);
                                }
                            }
                            (None, (None, None)) => {}
                            _ => summary.mismatches += 1,
                        }
                    }
                }
            }
        }
    }
    summary
}

fn main() {
    let wide_1440 = camera("blackfly_wide.yaml");
    let wide_640 = camera("wide_640x480.yaml");
    let pinhole = |m: CameraModel| CameraModel::new(*m.intrinsics(), Distortion::None).unwrap();
    let cases = [
        ("1440×1088", "wide-angle (plumb_bob)", wide_1440),
        ("1440×1088", "none", pinhole(wide_1440)),
        (
            "1440×1088",
            "fisheye (equidistant)",
            camera("blackfly_fisheye.yaml"),
        ),
        ("640×480", "wide-angle (plumb_bob)", wide_640),
        ("640×480", "none", pinhole(wide_640)),
    ];
    println!("| size | distortion | S max | S p99 | L max | L p99 | S max, all ground | ground/sky mismatches | refined cells |");
    println!("|---|---|---|---|---|---|---|---|---|");
    for (size, lens, model) in cases {
        let mut s = measure(model);
        let pct = |v: f32| format!("{:.3} %", 100.0 * v);
        println!(
            "| {size} | {lens} | {} | {} | {} | {} | {} | {} of {} | {:.1} % |",
            pct(percentile(&mut s.scale_errors, 1.0)),
            pct(percentile(&mut s.scale_errors, 0.99)),
            pct(percentile(&mut s.line_errors, 1.0)),
            pct(percentile(&mut s.line_errors, 0.99)),
            pct(s.far_scale_error),
            s.mismatches,
            s.ground_pixels,
            100.0 * s.refined_cells as f64 / s.cells as f64,
        );
    }
}
