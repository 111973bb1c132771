//! Tests of the grid, its expansion and the ray table against the exact
//! per-pixel evaluation.

mod rays_and_visits;

use std::vec;
use std::vec::Vec;

use core::ops::Range;

use glam::Vec2;

use super::*;
use crate::camera::tests::{blackfly_intrinsics, fisheye, wide_plumb_bob};
use crate::camera::{CameraModel, Distortion, Intrinsics};
use crate::image::Image;
use crate::pose::CameraPose;
use crate::projection::CameraGeometry;

type Grid = ScaleGrid<2048>;

fn pose(height_m: f32, pitch_deg: f32, roll_deg: f32) -> CameraPose {
    CameraPose::from_height_and_angles(height_m, 0.1, pitch_deg.to_radians(), roll_deg.to_radians())
        .unwrap()
}

fn small_wide_camera() -> CameraModel {
    let intrinsics = Intrinsics {
        fx: 311.0,
        fy: 311.0,
        cx: 319.5,
        cy: 239.5,
        width: 640,
        height: 480,
    };
    CameraModel::new(intrinsics, *wide_plumb_bob().distortion()).unwrap()
}

fn maps(grid: &Grid, exact: bool) -> (Vec<u32>, Vec<u16>) {
    let (w, h) = (grid.width, grid.height);
    let mut scale = vec![0u32; (w * h) as usize];
    let mut line = vec![0u16; (w * h) as usize];
    let mut scale_image = Image::new(&mut scale[..], w, h).unwrap();
    let mut line_image = Image::new(&mut line[..], w, h).unwrap();
    if exact {
        grid.fill(&mut (&mut scale_image, &mut line_image), Evaluation::Exact)
            .unwrap();
    } else {
        grid.fill(
            &mut (&mut scale_image, &mut line_image),
            Evaluation::Interpolated,
        )
        .unwrap();
    }
    (scale, line)
}

#[test]
fn one_map_alone_equals_both_at_once() {
    let geometry = CameraGeometry::new(small_wide_camera(), pose(0.5, 12.0, 4.0));
    let mut grid = Grid::new();
    grid.compute(
        &geometry,
        640,
        480,
        MapTransform::IDENTITY,
        ScaleGridConfig::default(),
    )
    .unwrap();
    let (scale, line) = maps(&grid, false);
    let mut alone = vec![0u32; scale.len()];
    grid.fill(
        &mut Image::new(&mut alone[..], 640, 480).unwrap(),
        Evaluation::Interpolated,
    )
    .unwrap();
    assert_eq!(alone, scale);
    let mut alone = vec![0u16; line.len()];
    grid.fill(
        &mut Image::new(&mut alone[..], 640, 480).unwrap(),
        Evaluation::Interpolated,
    )
    .unwrap();
    assert_eq!(alone, line);
    let mut exact = vec![0u16; line.len()];
    grid.fill(
        &mut Image::new(&mut exact[..], 640, 480).unwrap(),
        Evaluation::Exact,
    )
    .unwrap();
    assert_eq!(exact, maps(&grid, true).1);
}

/// Relative errors of the interpolated maps against the exact ones, and the
/// number of pixels where they disagree on seeing the ground.
fn errors(grid: &Grid) -> (Vec<f32>, Vec<f32>, usize) {
    let (scale, line) = maps(grid, false);
    let (exact_scale, exact_line) = maps(grid, true);
    let mut mismatches = 0;
    let (mut scale_errors, mut line_errors) = (Vec::new(), Vec::new());
    for i in 0..scale.len() {
        match (scale_px_per_m(scale[i]), scale_px_per_m(exact_scale[i])) {
            (Some(a), Some(b)) => scale_errors.push((a - b).abs() / b),
            (None, None) => {}
            _ => mismatches += 1,
        }
        match (line_width_px(line[i]), line_width_px(exact_line[i])) {
            (Some(a), Some(b)) if b > 0.5 => line_errors.push((a - b).abs() / b),
            (Some(_), Some(_)) | (None, None) => {}
            _ => mismatches += 1,
        }
    }
    (scale_errors, line_errors, mismatches)
}

fn percentile(mut values: Vec<f32>, fraction: f32) -> f32 {
    values.sort_by(f32::total_cmp);
    values[((values.len() - 1) as f32 * fraction) as usize]
}

#[test]
fn straight_down_pinhole_is_f_over_h_everywhere() {
    let camera = CameraModel::new(blackfly_intrinsics(), Distortion::None).unwrap();
    let geometry = CameraGeometry::new(camera, pose(0.5, 90.0, 0.0));
    let mut grid = Grid::new();
    grid.compute(
        &geometry,
        1440,
        1088,
        MapTransform::IDENTITY,
        ScaleGridConfig::default(),
    )
    .unwrap();
    let (scale, line) = maps(&grid, false);
    let expected_scale = (1400.0 * 65536.0) as u32;
    let expected_line = (0.05 * 1400.0 * 64.0f32).round() as u16;
    // f32 carries 24 bits: at 1400 px/m that is 8 units of Q16.16.
    assert!(
        scale.iter().all(|s| s.abs_diff(expected_scale) <= 16),
        "{}",
        scale[0]
    );
    assert!(line.iter().all(|l| *l == expected_line));
    assert_eq!(grid.ground_nodes(), Grid::nodes_needed(1440, 1088));
}

#[test]
fn interpolation_tracks_the_exact_map_across_poses_and_lenses() {
    let cameras = [
        small_wide_camera(),
        CameraModel::new(*small_wide_camera().intrinsics(), Distortion::None).unwrap(),
    ];
    for camera in cameras {
        for (height, pitch, roll) in [(0.35, 5.0, 8.0), (0.55, 35.0, -10.0), (0.9, 70.0, 3.0)] {
            let geometry = CameraGeometry::new(camera, pose(height, pitch, roll));
            let mut grid = Grid::new();
            grid.compute(
                &geometry,
                640,
                480,
                MapTransform::IDENTITY,
                ScaleGridConfig::default(),
            )
            .unwrap();
            let (scale_errors, line_errors, mismatches) = errors(&grid);
            assert_eq!(
                mismatches, 0,
                "ground/sky disagreement at pose {height} {pitch} {roll}"
            );
            assert!(scale_errors.len() > 1000);
            let p99 = percentile(scale_errors.clone(), 0.99);
            let max = percentile(scale_errors, 1.0);
            assert!(
                p99 < 0.01 && max < 0.05,
                "S p99 {p99} max {max} at {pitch}°"
            );
            let line_p99 = percentile(line_errors, 0.99);
            assert!(line_p99 < 0.02, "L p99 {line_p99} at {pitch}°");
        }
    }
}

#[test]
fn maps_at_another_resolution_are_in_map_pixels() {
    let geometry = CameraGeometry::new(wide_plumb_bob(), pose(0.6, 40.0, 0.0));
    let mut full = Grid::new();
    full.compute(
        &geometry,
        1440,
        1088,
        MapTransform::IDENTITY,
        ScaleGridConfig::default(),
    )
    .unwrap();
    // A quarter-resolution map whose pixel (x, y) is camera pixel (4x + 1.5, 4y + 1.5).
    let mut quarter = ScaleGrid::<256>::new();
    let transform = MapTransform::new(4.0, 1.5, 1.5).unwrap();
    quarter
        .compute(&geometry, 360, 272, transform, ScaleGridConfig::default())
        .unwrap();
    let (s_camera, l_camera) = full.exact_at(4 * 100 + 1, 4 * 200 + 1).unwrap();
    let (s_map, l_map) = quarter.exact_at(100, 200).unwrap();
    // Camera pixel 401.5 vs 401: the maps vary slowly, 0.2 % is ample.
    assert!((s_map * 4.0 - s_camera).abs() < s_camera * 2e-3);
    assert!((l_map * 4.0 - l_camera).abs() < l_camera * 2e-3);
}

#[test]
fn a_grid_for_one_map_refines_less_and_keeps_that_map() {
    let geometry = CameraGeometry::new(small_wide_camera(), pose(0.5, 4.0, 3.0));
    let (w, h) = (640, 480);
    let config = |maps| ScaleGridConfig {
        refine_tolerance: 0.03,
        maps,
        ..ScaleGridConfig::default()
    };
    let mut both = Grid::new();
    both.compute(
        &geometry,
        w,
        h,
        MapTransform::IDENTITY,
        config(GridMaps::Both),
    )
    .unwrap();
    let (mut exact_scale, mut exact_line) =
        (vec![0u32; (w * h) as usize], vec![0u16; (w * h) as usize]);
    both.fill(
        &mut (
            &mut Image::new(&mut exact_scale[..], w, h).unwrap(),
            &mut Image::new(&mut exact_line[..], w, h).unwrap(),
        ),
        Evaluation::Exact,
    )
    .unwrap();
    let mut fewer = 0;
    for maps in [GridMaps::Scale, GridMaps::LineWidth] {
        let mut one = Grid::new();
        one.compute(&geometry, w, h, MapTransform::IDENTITY, config(maps))
            .unwrap();
        assert!(one.cell_counts().refined <= both.cell_counts().refined);
        fewer += (one.cell_counts().refined < both.cell_counts().refined) as u32;
        let mut scale = vec![0u32; (w * h) as usize];
        let mut line = vec![0u16; (w * h) as usize];
        let mut scale_image = Image::new(&mut scale[..], w, h).unwrap();
        let mut line_image = Image::new(&mut line[..], w, h).unwrap();
        let mut errors = Vec::new();
        if maps == GridMaps::Scale {
            one.fill(&mut scale_image, Evaluation::Interpolated)
                .unwrap();
            assert_eq!(
                one.fill(&mut line_image, Evaluation::Interpolated),
                Err(ScaleMapError::NotRefinedFor)
            );
            for (a, b) in scale.iter().zip(&exact_scale) {
                if let (Some(a), Some(b)) = (scale_px_per_m(*a), scale_px_per_m(*b)) {
                    errors.push((a - b).abs() / b);
                }
            }
        } else {
            one.fill(&mut line_image, Evaluation::Interpolated).unwrap();
            assert_eq!(
                one.fill(&mut scale_image, Evaluation::Interpolated),
                Err(ScaleMapError::NotRefinedFor)
            );
            for (a, b) in line.iter().zip(&exact_line) {
                if let (Some(a), Some(b)) = (line_width_px(*a), line_width_px(*b)) {
                    if b > 0.5 {
                        errors.push((a - b).abs() / b);
                    }
                }
            }
        }
        assert!(percentile(errors, 0.99) < 0.03, "{maps:?}");
    }
    assert!(fewer > 0);
}

#[test]
fn fisheye_maps_are_refined_where_needed() {
    let geometry = CameraGeometry::new(fisheye(), pose(0.5, 20.0, 5.0));
    let mut grid = Grid::new();
    grid.compute(
        &geometry,
        1440,
        1088,
        MapTransform::IDENTITY,
        ScaleGridConfig::default(),
    )
    .unwrap();
    let (scale_errors, _, mismatches) = errors(&grid);
    assert!(mismatches < 50, "{mismatches}");
    assert!(percentile(scale_errors, 0.99) < 0.01);
}

#[test]
fn bad_requests_are_errors() {
    let geometry = CameraGeometry::new(wide_plumb_bob(), pose(0.5, 30.0, 0.0));
    let mut tiny = ScaleGrid::<10>::new();
    let config = ScaleGridConfig::default();
    assert_eq!(
        tiny.compute(&geometry, 1440, 1088, MapTransform::IDENTITY, config),
        Err(ScaleMapError::GridTooSmall { needed: 46 * 35 })
    );
    let mut out = [0u32; 4];
    let mut image = Image::new(&mut out[..], 2, 2).unwrap();
    assert_eq!(
        tiny.fill(&mut image, Evaluation::Interpolated),
        Err(ScaleMapError::NotComputed)
    );
    let mut grid = Grid::new();
    assert_eq!(
        grid.compute(&geometry, 0, 10, MapTransform::IDENTITY, config),
        Err(ScaleMapError::ZeroSize)
    );
    let bad = ScaleGridConfig {
        line_width_m: f32::NAN,
        ..config
    };
    assert_eq!(
        grid.compute(&geometry, 64, 64, MapTransform::IDENTITY, bad),
        Err(ScaleMapError::InvalidConfig)
    );
    grid.compute(&geometry, 64, 64, MapTransform::IDENTITY, config)
        .unwrap();
    assert_eq!(
        grid.fill(&mut image, Evaluation::Interpolated),
        Err(ScaleMapError::SizeMismatch {
            width: 64,
            height: 64
        })
    );
    assert_eq!(
        MapTransform::new(0.0, 0.0, 0.0),
        Err(ScaleMapError::InvalidTransform)
    );
    // A long lens 2 cm above the field: 250 px/m line width overflows nothing,
    // but S = 10⁶ px/m is beyond Q16.16.
    let long_lens = CameraModel::new(
        Intrinsics {
            fx: 20_000.0,
            fy: 20_000.0,
            ..blackfly_intrinsics()
        },
        Distortion::None,
    )
    .unwrap();
    let close = CameraGeometry::new(long_lens, pose(0.02, 90.0, 0.0));
    assert!(matches!(
        grid.compute(&close, 64, 64, MapTransform::IDENTITY, config),
        Err(ScaleMapError::ScaleOutOfRange { .. }) | Err(ScaleMapError::LineWidthOutOfRange { .. })
    ));
    // A compute that fails leaves no grid to fill, not the last good
    // grid's nodes mixed with the failed one's.
    let mut good = vec![0u32; 64 * 64];
    let mut good = Image::new(&mut good[..], 64, 64).unwrap();
    grid.compute(&geometry, 64, 64, MapTransform::IDENTITY, config)
        .unwrap();
    assert_eq!(grid.fill(&mut good, Evaluation::Interpolated), Ok(()));
    assert!(grid
        .compute(&close, 64, 64, MapTransform::IDENTITY, config)
        .is_err());
    assert_eq!(
        grid.fill(&mut good, Evaluation::Interpolated),
        Err(ScaleMapError::NotComputed)
    );
}

#[test]
fn sky_only_camera_fills_the_sentinel() {
    let geometry = CameraGeometry::new(wide_plumb_bob(), pose(0.5, -80.0, 0.0));
    let mut grid = ScaleGrid::<64>::new();
    grid.compute(
        &geometry,
        100,
        80,
        MapTransform::IDENTITY,
        ScaleGridConfig::default(),
    )
    .unwrap();
    assert_eq!(grid.ground_nodes(), 0);
    let mut out = vec![0u16; 8000];
    grid.fill(
        &mut Image::new(&mut out[..], 100, 80).unwrap(),
        Evaluation::Interpolated,
    )
    .unwrap();
    assert!(out.iter().all(|v| *v == NO_GROUND_LINE_WIDTH));
}

/// Any pose and map size: compute either succeeds or returns an error, and
/// fill never panics or leaves a pixel unwritten; most cases must compute.
#[test]
fn any_pose_fills_without_panicking() {
    let strategy = (
        0.01f32..5.0,
        -4.0f32..4.0,
        -4.0f32..4.0,
        -4.0f32..4.0,
        1u32..200,
        1u32..150,
        proptest::bool::ANY,
    );
    crate::testing::run_counting(48, 30, strategy, |case| {
        let (height, yaw, pitch, roll, width, map_height, fisheye_lens) = case;
        let camera = if fisheye_lens {
            fisheye()
        } else {
            wide_plumb_bob()
        };
        let pose = CameraPose::from_height_and_angles(height, yaw, pitch, roll).unwrap();
        let geometry = CameraGeometry::new(camera, pose);
        let mut grid = ScaleGrid::<64>::new();
        let transform = MapTransform::new(1440.0 / width as f32, 0.0, 0.0).unwrap();
        if grid
            .compute(
                &geometry,
                width,
                map_height,
                transform,
                ScaleGridConfig::default(),
            )
            .is_err()
        {
            return Ok(false);
        }
        const UNWRITTEN: u16 = 0xABCD;
        let mut out = vec![UNWRITTEN; (width * map_height) as usize];
        grid.fill(
            &mut Image::new(&mut out[..], width, map_height).unwrap(),
            Evaluation::Interpolated,
        )
        .unwrap();
        proptest::prop_assert!(out.iter().all(|v| *v != UNWRITTEN));
        Ok(true)
    });
}
