//! Tests of the whole detector: bad input, the span thresholds against the
//! per-pixel test; the drivers against each other (`equivalence`) and the
//! row driver's refusals (`row_driver`).

use std::vec;
use std::vec::Vec;

use glam::Vec2;

use super::drivers::strips::StripScratch;
use super::drivers::{rows, strips};
use super::stages::colour::{self, GreenLut, GREEN};
use super::stages::distance::distance_transform;
use super::stages::field_model::FieldModelStorage;
use super::stages::opening::{self, MorphologyScratch};
use super::stages::row_clusters::ColumnEnds;
use super::stages::threshold::SurvivorTest;
use super::*;
use crate::camera::{CameraModel, Distortion, Intrinsics};
use crate::image::Image;
use crate::pose::CameraPose;
use crate::projection::CameraGeometry;
use crate::scale_map::{Evaluation, LineWidthRow, MapTransform, RayTable, ScaleGrid};

fn camera(width: u32, height: u32, wide: bool) -> CameraModel {
    let intrinsics = Intrinsics {
        fx: width as f32 * 0.5,
        fy: width as f32 * 0.5,
        cx: (width as f32 - 1.0) / 2.0,
        cy: (height as f32 - 1.0) / 2.0,
        width,
        height,
    };
    let distortion = if wide {
        Distortion::PlumbBob {
            k1: -0.28,
            k2: 0.07,
            p1: 4e-4,
            p2: -3e-4,
            k3: -0.004,
        }
    } else {
        Distortion::None
    };
    CameraModel::new(intrinsics, distortion).unwrap()
}

type Small = ObstacleWorkspace<[u8; workspace_bytes(48, 36)], [u16; workspace_words(48, 36, 256)]>;

#[test]
fn span_thresholds_equal_the_per_pixel_test() {
    // Every linear span of a real map, with distances sweeping through
    // each span's thresholds: the two-threshold shortcut must give what
    // the test gives with L pixel by pixel. A small margin and a large
    // factor widen the band where L itself is needed.
    let geometry = CameraGeometry::new(
        camera(640, 480, true),
        CameraPose::from_height_and_angles(0.5, 0.0, 0.5, 0.05).unwrap(),
    );
    let mut grid = ScaleGrid::<{ ScaleGrid::<1>::nodes_needed(640, 480) }>::new();
    let grid_config = ScaleGridConfig {
        line_width_m: 0.4,
        refine_tolerance: LINE_WIDTH_TOLERANCE,
        maps: GridMaps::LineWidth,
        ..ScaleGridConfig::DEFAULT
    };
    grid.compute(&geometry, 640, 480, MapTransform::IDENTITY, grid_config)
        .unwrap();
    for config in [
        ObstacleConfig::default(),
        ObstacleConfig {
            line_margin_px: 0.0,
            junction_factor: 4.0,
            ..ObstacleConfig::default()
        },
    ] {
        let test = SurvivorTest::new(&config);
        let mut buffer = vec![0u16; 640 * 480];
        let mut image = Image::new(&mut buffer[..], 640, 480).unwrap();
        let (mut spans, mut in_band) = (0, 0);
        grid.visit_line_width(
            &mut image,
            None,
            |_, _, _| false,
            |span, y, _, line| {
                let LineWidthRow::Linear(row) = line else {
                    return;
                };
                spans += 1;
                let centre = test.bound(row.value(0)) / (128 * 256);
                let distances: Vec<u16> = (0..span.len() as u32)
                    .map(|j| (centre + (j * 7 + y) % 9).saturating_sub(4) as u16)
                    .collect();
                test.apply(span, &distances, line);
                for (j, (&result, &d)) in span.iter().zip(&distances).enumerate() {
                    let expected = test.survives(d, row.value(j as u32));
                    assert_eq!(result != 0, expected, "y {y} j {j} d {d}");
                }
                let (low, high) = row.bounds(span.len() as u32);
                in_band += (test.bound(high) / 32768 > test.bound(low) / 32768) as u32;
            },
        )
        .unwrap();
        assert!(
            spans > 100 && in_band > 0,
            "{spans} spans, {in_band} with a band"
        );
    }
}

#[test]
fn wrong_frames_and_settings_are_errors() {
    let geometry = CameraGeometry::new(
        camera(48, 36, false),
        CameraPose::from_height_and_angles(0.5, 0.0, 0.6, 0.0).unwrap(),
    );
    let mut workspace = Small::new();
    let mut out = Obstacles::<16, 8>::default();
    let frame = vec![0u8; 40 * 36 * 3];
    let image = Image::with_layout(&frame[..], 40, 36, 3, 120).unwrap();
    assert_eq!(
        workspace.detect(
            &mut ScaleGrid::<16>::new(),
            &image,
            &geometry,
            &ObstacleConfig::default(),
            None,
            &mut out
        ),
        Err(ObstacleError::FrameMismatch {
            width: 48,
            height: 36
        })
    );
    let frame = vec![0u8; 48 * 36 * 3];
    let image = Image::with_layout(&frame[..], 48, 36, 3, 144).unwrap();
    let bad = ObstacleConfig {
        max_range_m: f32::NAN,
        ..ObstacleConfig::default()
    };
    assert_eq!(
        workspace.detect(
            &mut ScaleGrid::<16>::new(),
            &image,
            &geometry,
            &bad,
            None,
            &mut out
        ),
        Err(ObstacleError::InvalidConfig)
    );
    // An all-black frame: one big cluster below the horizon, nothing green.
    workspace
        .detect(
            &mut ScaleGrid::<16>::new(),
            &image,
            &geometry,
            &ObstacleConfig::default(),
            None,
            &mut out,
        )
        .unwrap();
    assert_eq!(out.clusters, 1);
    // No green anywhere: the cluster reaches the bottom edge in every
    // column, so each column's point is its bottom pixel, projected; those
    // within range fill the 16 places in column order, the rest are counted.
    let within_range: Vec<u32> = (0..48)
        .filter(|&x| {
            let ground = geometry
                .pixel_to_ground(Point2::new(x as f32, 35.0))
                .unwrap();
            libm::hypotf(ground.x(), ground.y()) <= ObstacleConfig::default().max_range_m
        })
        .collect();
    assert!(
        within_range.len() > 16,
        "{} columns in range",
        within_range.len()
    );
    let columns: Vec<u32> = out.points.iter().map(|p| p.pixel.x() as u32).collect();
    assert_eq!(columns, within_range[..16]);
    assert!(out
        .points
        .iter()
        .all(|p| p.pixel.y() == 35.0 && p.cluster == 1));
    assert_eq!(out.dropped_points as usize, within_range.len() - 16);
    let mut buffers_too_small = vec![0u8; 10];
    let result = Buffers::new(
        48,
        36,
        BufferSlices {
            mask: &mut buffers_too_small,
            temp: &mut [],
            distance: &mut [],
            labels: &mut [],
            counts: &mut [],
            row: &mut [],
            parents: &mut [],
            seen: &mut [],
        },
    );
    assert_eq!(
        result.err(),
        Some(ObstacleError::BuffersTooSmall {
            buffer: Buffer::Mask,
            needed: 48 * 36
        })
    );
    // Buffers checked for one size refuse a frame of another.
    let mut workspace = Small::new();
    let result = detect(
        &image,
        &geometry,
        &ObstacleConfig::default(),
        &mut ScaleGrid::<16>::new(),
        workspace.buffers(40, 30).unwrap(),
        &mut out,
    );
    assert_eq!(
        result,
        Err(ObstacleError::BuffersMismatch {
            width: 40,
            height: 30
        })
    );
}

#[test]
fn workspace_sizes_saturate_instead_of_wrapping() {
    // 2 · (2³² − 1)² bytes fit no usize: the size saturates and the
    // workspace refuses it.
    assert_eq!(workspace_bytes(u32::MAX, u32::MAX), usize::MAX);
    let mut workspace = Small::new();
    assert!(matches!(
        workspace.buffers(u32::MAX, u32::MAX),
        Err(ObstacleError::BuffersTooSmall {
            buffer: Buffer::WorkspaceBytes,
            ..
        })
    ));
}

/// The whole entry point on any frame, pose and settings: a result or an
/// error, never a panic; most cases must get through to the detector.
#[test]
fn any_input_never_panics() {
    let strategy = (
        proptest::collection::vec(proptest::num::u8::ANY, 48 * 36 * 3),
        (0.01f32..3.0, -4.0f32..4.0, -4.0f32..4.0, -4.0f32..4.0),
        proptest::bool::ANY,
        proptest::collection::vec(proptest::num::u8::ANY, 6),
        -2.0f32..600.0,
        -1.0f32..50.0,
        0u32..70,
        0u32..8,
        proptest::bool::ANY,
    );
    // Most settings are valid (threshold bounds in order; a margin, range,
    // radius or column step out of range now and then): about two thirds
    // of the cases must run both detectors.
    crate::testing::run_counting(64, 32, strategy, |case| {
        let (
            frame,
            (height, yaw, pitch, roll),
            wide,
            bounds,
            margin,
            range,
            opening_radius,
            column_step,
            cross,
        ) = case;
        let geometry = CameraGeometry::new(
            camera(48, 36, wide),
            CameraPose::from_height_and_angles(height, yaw, pitch, roll).unwrap(),
        );
        let ordered = |a: u8, b: u8| (a.min(b), a.max(b));
        let (h_min, h_max) = ordered(bounds[0] % 181, bounds[1] % 181);
        let (s_min, s_max) = ordered(bounds[2], bounds[3]);
        let (v_min, v_max) = ordered(bounds[4], bounds[5]);
        let config = ObstacleConfig {
            thresholds: GreenThresholds::from_array([h_min, h_max, s_min, s_max, v_min, v_max]),
            green_mode: if column_step % 2 == 0 {
                GreenMode::Auto
            } else {
                GreenMode::Fixed
            },
            channel_order: if cross {
                ChannelOrder::Bgr
            } else {
                ChannelOrder::Rgb
            },
            opening_element: if cross {
                Element::Cross
            } else {
                Element::Square
            },
            opening_radius,
            line_width_m: 0.05,
            line_margin_px: margin,
            junction_factor: 1.0 + (opening_radius % 4) as f32,
            max_range_m: range,
            column_step,
        };
        let mut workspace = Small::new();
        let mut field_model = std::boxed::Box::new(FieldModelStorage::<512>::new());
        let mut out = Obstacles::<32, 8>::default();
        let image = Image::with_layout(&frame[..], 48, 36, 3, 144).unwrap();
        let mut ran = 0;
        if workspace
            .detect(
                &mut ScaleGrid::<16>::new(),
                &image,
                &geometry,
                &config,
                Some(field_model.parts()),
                &mut out,
            )
            .is_ok()
        {
            proptest::prop_assert!(out.points.iter().all(|p| p.distance_m <= range));
            ran += 1;
        }
        // The same through caller buffers with the lookup table (for the
        // default thresholds) and the camera's ray table.
        let config = ObstacleConfig {
            thresholds: GreenThresholds::default(),
            ..config
        };
        let rays = RayTable::build(
            geometry.model(),
            48,
            36,
            MapTransform::IDENTITY,
            vec![Vec2::ZERO; 48 * 36],
        )
        .unwrap();
        let pixels = 48 * 36;
        let (mut mask, mut temp) = (vec![0u8; pixels], vec![0u8; pixels]);
        let (mut distance, mut labels) = (vec![0u16; pixels], vec![0u16; pixels]);
        let (mut counts, mut row) = (vec![0u16; 48], vec![0u8; 48]);
        let (mut parents, mut seen) = (vec![0u16; 256], vec![0u16; 256]);
        let mut buffers = Buffers::new(
            48,
            36,
            BufferSlices {
                mask: &mut mask,
                temp: &mut temp,
                distance: &mut distance,
                labels: &mut labels,
                counts: &mut counts,
                row: &mut row,
                parents: &mut parents,
                seen: &mut seen,
            },
        )
        .unwrap();
        buffers.green_lut = Some(default_lut().view());
        buffers.rays = Some(rays.view());
        buffers.field_model = Some(field_model.parts());
        let mut out = Obstacles::<32, 8>::default();
        if detect(
            &image,
            &geometry,
            &config,
            &mut ScaleGrid::<16>::new(),
            buffers,
            &mut out,
        )
        .is_ok()
        {
            proptest::prop_assert!(out.points.iter().all(|p| p.distance_m <= range));
            ran += 1;
        }
        Ok(ran == 2)
    });
}

/// A 64×96 frame of 8×8 blocks (8 a row): field green, line white or
/// robot black.
fn block_frame(blocks: &[u8]) -> Vec<u8> {
    let mut frame = vec![0u8; 64 * 96 * 3];
    for (i, pixel) in frame.chunks_exact_mut(3).enumerate() {
        let (x, y) = (i % 64, i / 64);
        let colour = match blocks[(y / 8) * 8 + x / 8] % 3 {
            0 => [40, 160, 50],
            1 => [240, 240, 240],
            _ => [20, 20, 20],
        };
        pixel.copy_from_slice(&colour);
    }
    frame
}

/// The lookup table of the default thresholds, built once for all cases.
fn default_lut() -> &'static GreenLut<Vec<u32>> {
    static LUT: std::sync::OnceLock<GreenLut<Vec<u32>>> = std::sync::OnceLock::new();
    LUT.get_or_init(|| {
        GreenLut::build(&GreenThresholds::default(), vec![0u32; colour::LUT_WORDS]).unwrap()
    })
}

mod equivalence;
mod row_driver;
