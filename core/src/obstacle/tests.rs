//! Tests of the whole detector: bad input, the band against the whole frame,
//! the span thresholds against the per-pixel test, the grouped boundary scan
//! against a column-at-a-time scan.

use std::vec;
use std::vec::Vec;

use super::boundary::{group_events, SCAN_LANES, SCAN_LANE_EVENTS};
use super::*;
use crate::camera::{CameraModel, Distortion, Intrinsics};
use crate::pose::CameraPose;
use crate::scale_map::{Evaluation, LineWidthRow, MapTransform};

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
    let result = detect(
        &image,
        &geometry,
        &ObstacleConfig::default(),
        &mut ScaleGrid::<16>::new(),
        Buffers {
            mask: &mut buffers_too_small,
            temp: &mut [],
            distance: &mut [],
            labels: &mut [],
            counts: &mut [],
            row: &mut [],
            parents: &mut [],
            seen: &mut [],
            green_lut: None,
            hs_table: None,
            rays: None,
            field_colour: None,
        },
        &mut out,
    );
    assert_eq!(
        result,
        Err(ObstacleError::BuffersTooSmall {
            buffer: Buffer::Mask,
            needed: 48 * 36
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
        let mut out = Obstacles::<32, 8>::default();
        let image = Image::with_layout(&frame[..], 48, 36, 3, 144).unwrap();
        let mut ran = 0;
        if workspace
            .detect(
                &mut ScaleGrid::<16>::new(),
                &image,
                &geometry,
                &config,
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
        let buffers = Buffers {
            mask: &mut mask,
            temp: &mut temp,
            distance: &mut distance,
            labels: &mut labels,
            counts: &mut counts,
            row: &mut row,
            parents: &mut parents,
            seen: &mut seen,
            green_lut: Some(default_lut().view()),
            hs_table: None,
            rays: Some(rays.view()),
            field_colour: None,
        };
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

/// The survivors of the whole frame, pixel by pixel: green filter,
/// opening and distance transform on every row, the filled line-width
/// map and the per-pixel test. The reference of the band.
fn whole_frame_survivors(
    frame: &Image<&[u8], u8>,
    geometry: &CameraGeometry,
    config: &ObstacleConfig,
) -> Vec<bool> {
    let (width, height) = (frame.width(), frame.height());
    let pixels = (width * height) as usize;
    let (mut mask, mut temp) = (vec![0u8; pixels], vec![0u8; pixels]);
    let mut mask = Image::new(&mut mask[..], width, height).unwrap();
    hsv::green_mask(frame, &config.thresholds, config.channel_order, &mut mask).unwrap();
    let (mut counts, mut row) = (vec![0u16; width as usize], vec![0u8; width as usize]);
    morphology::open(
        &mut mask,
        &mut Image::new(&mut temp[..], width, height).unwrap(),
        config.opening_element,
        config.opening_radius,
        GREEN,
        MorphologyScratch {
            counts: &mut counts,
            row: &mut row,
        },
    )
    .unwrap();
    let mut distance = vec![0u16; pixels];
    distance_transform(
        &mask,
        &mut Image::new(&mut distance[..], width, height).unwrap(),
    )
    .unwrap();
    let mut grid = ScaleGrid::<{ ScaleGrid::<1>::nodes_needed(64, 96) }>::new();
    grid.compute(
        geometry,
        width,
        height,
        MapTransform::IDENTITY,
        config.grid_config(),
    )
    .unwrap();
    let mut line_width = vec![0u16; pixels];
    grid.fill(
        &mut Image::new(&mut line_width[..], width, height).unwrap(),
        Evaluation::Interpolated,
    )
    .unwrap();
    let test = SurvivorTest::new(config);
    distance
        .iter()
        .zip(&line_width)
        .map(|(&d, &l)| test.survives(d, l))
        .collect()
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

/// Runs the detector on the test workspace; the survivors and the band.
fn band_survivors(
    frame: &Image<&[u8], u8>,
    geometry: &CameraGeometry,
    config: &ObstacleConfig,
) -> Result<(Vec<bool>, u32), ObstacleError> {
    let mut workspace = ObstacleWorkspace::<
        [u8; workspace_bytes(64, 96)],
        [u16; workspace_words(64, 96, 1024)],
    >::new();
    let mut grid = ScaleGrid::<{ ScaleGrid::<1>::nodes_needed(64, 96) }>::new();
    let mut out = Obstacles::<64, 8>::default();
    workspace.detect(&mut grid, frame, geometry, config, &mut out)?;
    let survivors = workspace.labels().iter().map(|&l| l != 0).collect();
    Ok((survivors, out.band_start_row))
}

#[test]
fn a_line_too_wide_for_the_band_runs_the_frame_whole() {
    // Horizon at row 65 (looking up), so the grid's first ground row is
    // 64 and the band starts at 48; a 1.5 m "line" is wider near the
    // horizon than the guard band can hold, so the band fails its proof.
    let geometry = CameraGeometry::new(
        camera(64, 96, false),
        CameraPose::from_height_and_angles(0.5, 0.0, -0.5, 0.0).unwrap(),
    );
    let blocks: Vec<u8> = (0..96)
        .map(|i| if i < 64 { 2 } else { (i % 5 == 0) as u8 * 2 })
        .collect();
    let frame = block_frame(&blocks);
    let frame = Image::with_layout(&frame[..], 64, 96, 3, 192).unwrap();
    for (line_width_m, whole) in [(0.05, false), (1.5, true)] {
        let config = ObstacleConfig {
            line_width_m,
            ..ObstacleConfig::default()
        };
        let (survivors, band_start) = band_survivors(&frame, &geometry, &config).unwrap();
        assert_eq!(survivors, whole_frame_survivors(&frame, &geometry, &config));
        let expected = if whole { 0 } else { 64 - BAND_GUARD_ROWS };
        assert_eq!(band_start, expected, "{line_width_m} m");
    }
}

proptest::proptest! {
    #![proptest_config(proptest::prelude::ProptestConfig::with_cases(96))]
    /// The band's survivors are the whole frame's, for horizons anywhere
    /// in the frame (or outside it), lines thin or far too wide.
    #[test]
    fn the_band_gives_the_survivors_of_the_whole_frame(
        blocks in proptest::collection::vec(proptest::num::u8::ANY, 96),
        height in 0.05f32..1.5,
        pitch in -0.9f32..0.9,
        roll in -0.3f32..0.3,
        wide in proptest::bool::ANY,
        line_width_m in 0.01f32..1.0,
        opening_radius in 0u32..3,
    ) {
        let geometry = CameraGeometry::new(
            camera(64, 96, wide),
            CameraPose::from_height_and_angles(height, 0.0, pitch, roll).unwrap(),
        );
        let frame = block_frame(&blocks);
        let frame = Image::with_layout(&frame[..], 64, 96, 3, 192).unwrap();
        let config = ObstacleConfig {
            line_width_m,
            opening_radius,
            ..ObstacleConfig::default()
        };
        // A line wider than the map's range is an error of the grid, the
        // same for both.
        if let Ok((survivors, _)) = band_survivors(&frame, &geometry, &config) {
            proptest::prop_assert!(
                survivors == whole_frame_survivors(&frame, &geometry, &config)
            );
        }
    }
}

/// Each column's clusters bottom to top, brute force: `(row, label)` of
/// the first pixel of each label met.
fn column_events(
    labels: &[u16],
    width: usize,
    rows: core::ops::Range<u32>,
    x: usize,
) -> Vec<(u32, u16)> {
    let mut events: Vec<(u32, u16)> = Vec::new();
    for y in rows.rev() {
        let label = labels[y as usize * width + x];
        if label != 0 && events.iter().all(|&(_, met)| met != label) {
            events.push((y, label));
        }
    }
    events
}

proptest::proptest! {
    /// A group's lanes hold each column's clusters in the order a column
    /// scan meets them, or the group gives up (a column with more than
    /// `SCAN_LANE_EVENTS` clusters).
    #[test]
    fn group_scan_meets_what_each_column_meets(
        labels in proptest::collection::vec(0u16..40, 16 * 48),
        sparse in proptest::bool::ANY,
        start in 0u32..24,
    ) {
        // Sparse: mostly background, in runs, as real labels are.
        let labels: Vec<u16> = labels
            .iter()
            .enumerate()
            .map(|(i, &l)| if sparse && (l % 5 != 0 || (i / 16) % 3 == 0) { 0 } else { l / 2 })
            .collect();
        let rows = start..48;
        for first in [0u32, 8] {
            let expected: Vec<Vec<(u32, u16)>> = (0..SCAN_LANES)
                .map(|lane| column_events(&labels, 16, rows.clone(), first as usize + lane))
                .collect();
            match group_events(&labels, 16, rows.clone(), first) {
                Some(lanes) => {
                    for (lane, events) in lanes.iter().enumerate() {
                        proptest::prop_assert_eq!(&events[..], &expected[lane][..]);
                    }
                }
                None => proptest::prop_assert!(
                    expected.iter().any(|events| events.len() > SCAN_LANE_EVENTS)
                ),
            }
        }
    }
}

/// The lookup table of the default thresholds, built once for all cases.
fn default_lut() -> &'static GreenLut<Vec<u32>> {
    static LUT: std::sync::OnceLock<GreenLut<Vec<u32>>> = std::sync::OnceLock::new();
    LUT.get_or_init(|| {
        GreenLut::build(&GreenThresholds::default(), vec![0u32; hsv::LUT_WORDS]).unwrap()
    })
}

/// The detector in `strips` strips (one after the other): labels, opened
/// mask, points, clusters and objects, as [`band_survivors`] reads them.
#[allow(clippy::type_complexity)]
fn detect_both_ways(
    frame: &Image<&[u8], u8>,
    geometry: &CameraGeometry,
    config: &ObstacleConfig,
    strips: usize,
) -> Result<[(Vec<u16>, Vec<u8>, Obstacles<256, 8>); 2], ObstacleError> {
    let (width, height) = (64u32, 96u32);
    let mut results = Vec::new();
    for in_strips in [false, true] {
        let mut workspace = ObstacleWorkspace::<
            [u8; workspace_bytes(64, 96)],
            [u16; workspace_words(64, 96, 1024)],
        >::new();
        let mut grid = ScaleGrid::<{ ScaleGrid::<1>::nodes_needed(64, 96) }>::new();
        let mut out = Obstacles::<256, 8>::default();
        let strip_rows = height.div_ceil(strips as u32);
        let bytes = strips::strip_scratch_bytes(width, strip_rows, config.opening_radius);
        let words = strips::strip_scratch_words(width, strip_rows);
        let mut storage: Vec<(Vec<u8>, Vec<u8>, Vec<u16>, Vec<u16>, Vec<u8>)> = (0..strips)
            .map(|_| {
                (
                    vec![0; bytes],
                    vec![0; bytes],
                    vec![0; words],
                    vec![0; width as usize],
                    vec![0; width as usize],
                )
            })
            .collect();
        let mut scratch: Vec<StripScratch<'_>> = storage
            .iter_mut()
            .map(|(mask, temp, distance, counts, row)| StripScratch {
                mask,
                temp,
                distance,
                counts,
                row,
            })
            .collect();
        let buffers = workspace.buffers(width, height)?;
        if in_strips {
            let mut runner = strips::Sequential;
            let strips = Strips {
                scratch: &mut scratch,
                runner: &mut runner,
            };
            detect_in_strips(
                frame,
                geometry,
                config,
                &mut grid,
                buffers,
                strips,
                &mut out,
                |_| {},
            )?;
        } else {
            detect(frame, geometry, config, &mut grid, buffers, &mut out)?;
        }
        results.push((workspace.labels().to_vec(), workspace.mask().to_vec(), out));
    }
    let serial = results.remove(0);
    Ok([serial, results.remove(0)])
}

proptest::proptest! {
    #![proptest_config(proptest::prelude::ProptestConfig::with_cases(96))]
    /// In any number of strips the detector finds what it finds in one
    /// pass: the same survivors and cluster labels, the same opened mask,
    /// the same points in the same order, clusters and objects.
    #[test]
    fn strips_give_the_serial_result(
        blocks in proptest::collection::vec(proptest::num::u8::ANY, 96),
        height in 0.05f32..1.5,
        pitch in -0.9f32..0.9,
        roll in -0.3f32..0.3,
        wide in proptest::bool::ANY,
        line_width_m in 0.01f32..1.0,
        opening_radius in 0u32..3,
        strips in 1usize..7,
    ) {
        let geometry = CameraGeometry::new(
            camera(64, 96, wide),
            CameraPose::from_height_and_angles(height, 0.0, pitch, roll).unwrap(),
        );
        let frame = block_frame(&blocks);
        let frame = Image::with_layout(&frame[..], 64, 96, 3, 192).unwrap();
        let config = ObstacleConfig {
            line_width_m,
            opening_radius,
            ..ObstacleConfig::default()
        };
        if let Ok([serial, in_strips]) = detect_both_ways(&frame, &geometry, &config, strips) {
            proptest::prop_assert!(serial.0 == in_strips.0, "labels");
            proptest::prop_assert!(serial.1 == in_strips.1, "opened mask");
            proptest::prop_assert_eq!(&serial.2.points, &in_strips.2.points);
            proptest::prop_assert_eq!(serial.2.clusters, in_strips.2.clusters);
            proptest::prop_assert_eq!(&serial.2.objects, &in_strips.2.objects);
            proptest::prop_assert_eq!(serial.2.band_start_row, in_strips.2.band_start_row);
        }
    }
}

#[test]
fn strips_without_scratch_are_refused() {
    let geometry = CameraGeometry::new(
        camera(64, 96, false),
        CameraPose::from_height_and_angles(0.5, 0.0, 0.6, 0.0).unwrap(),
    );
    let frame = block_frame(&[0; 96]);
    let frame = Image::with_layout(&frame[..], 64, 96, 3, 192).unwrap();
    let mut workspace = ObstacleWorkspace::<
        [u8; workspace_bytes(64, 96)],
        [u16; workspace_words(64, 96, 1024)],
    >::new();
    let mut grid = ScaleGrid::<{ ScaleGrid::<1>::nodes_needed(64, 96) }>::new();
    let mut out = Obstacles::<64, 8>::default();
    let buffers = workspace.buffers(64, 96).unwrap();
    let strips = Strips {
        scratch: &mut [],
        runner: &mut strips::Sequential,
    };
    let config = ObstacleConfig::default();
    let result = detect_in_strips(
        &frame,
        &geometry,
        &config,
        &mut grid,
        buffers,
        strips,
        &mut out,
        |_| {},
    );
    assert_eq!(result, Err(ObstacleError::NoStrips));
}

/// The streaming detector on `frame` delivered row by row.
fn detect_row_by_row(
    frame: &Image<&[u8], u8>,
    geometry: &CameraGeometry,
    config: &ObstacleConfig,
    layout: &stream::StreamLayout,
) -> Result<Obstacles<256, 8>, stream::StreamedError<stream::PastLastRow>> {
    let width = frame.width();
    let mut bytes = vec![0u8; layout.bytes(width, config.opening_radius)];
    let mut words = vec![0u16; layout.words(width, 1024)];
    let mut ends: Vec<streaming::ColumnEnds> = vec![streaming::ColumnEnds::new(); width as usize];
    let buffers = stream::StreamBuffers::split(
        layout,
        width,
        config.opening_radius,
        &mut bytes,
        &mut words,
        &mut ends,
    )?;
    let mut grid = ScaleGrid::<{ ScaleGrid::<1>::nodes_needed(64, 96) }>::new();
    let mut out = Obstacles::<256, 8>::default();
    let mut rows = stream::ImageRows::new(frame);
    stream::detect_streamed(
        &mut rows, geometry, config, layout, &mut grid, buffers, None, &mut out,
    )?;
    Ok(out)
}

proptest::proptest! {
    #![proptest_config(proptest::prelude::ProptestConfig::with_cases(160))]
    /// Row by row, with any strip height and bound, the detector finds what
    /// it finds on the whole frame: the same points in the same order,
    /// clusters and objects; or it refuses a line too wide for the bound.
    #[test]
    fn rows_give_the_whole_frames_result(
        blocks in proptest::collection::vec(proptest::num::u8::ANY, 96),
        height in 0.05f32..1.5,
        pitch in -0.9f32..0.9,
        roll in -0.3f32..0.3,
        wide in proptest::bool::ANY,
        line_width_m in 0.01f32..0.3,
        opening_radius in 0u32..3,
        strip_rows in 1u32..40,
        bound in 30u16..400,
        column_step in 1u32..3,
    ) {
        let geometry = CameraGeometry::new(
            camera(64, 96, wide),
            CameraPose::from_height_and_angles(height, 0.0, pitch, roll).unwrap(),
        );
        let frame = block_frame(&blocks);
        let frame = Image::with_layout(&frame[..], 64, 96, 3, 192).unwrap();
        let config = ObstacleConfig {
            line_width_m,
            opening_radius,
            column_step,
            ..ObstacleConfig::default()
        };
        let layout = stream::StreamLayout { strip_rows, bound };
        let Ok([whole, _]) = detect_both_ways(&frame, &geometry, &config, 1) else {
            return Ok(());
        };
        match detect_row_by_row(&frame, &geometry, &config, &layout) {
            Ok(streamed) => {
                proptest::prop_assert_eq!(&streamed.points, &whole.2.points);
                proptest::prop_assert_eq!(streamed.clusters, whole.2.clusters);
                proptest::prop_assert_eq!(&streamed.objects, &whole.2.objects);
                proptest::prop_assert_eq!(streamed.dropped_points, whole.2.dropped_points);
            }
            Err(stream::StreamedError::Detector(ObstacleError::Stream(
                streaming::StreamError::Saturated { .. },
            ))) => {}
            Err(error) => proptest::prop_assert!(false, "{error}"),
        }
    }
}

/// A source that fails after some rows.
struct FailingRows<'a> {
    rows: stream::ImageRows<'a, &'a [u8]>,
    left: u32,
}

impl stream::LineSource for FailingRows<'_> {
    type Error = &'static str;

    fn next_row(&mut self) -> Result<&[u8], &'static str> {
        if self.left == 0 {
            return Err("cable pulled");
        }
        self.left -= 1;
        self.rows.next_row().map_err(|_| "past the end")
    }
}

#[test]
fn streaming_refuses_what_it_cannot_do_exactly() {
    let geometry = CameraGeometry::new(
        camera(64, 96, false),
        CameraPose::from_height_and_angles(0.5, 0.0, 0.6, 0.0).unwrap(),
    );
    let pixels = block_frame(&[0; 96]);
    let frame = Image::with_layout(&pixels[..], 64, 96, 3, 192).unwrap();
    let layout = stream::StreamLayout {
        strip_rows: 8,
        bound: 60,
    };
    let config = ObstacleConfig::default();
    let detector = |e: ObstacleError| Err(stream::StreamedError::Detector(e));
    // Auto field colour needs the whole frame first.
    let auto = ObstacleConfig {
        green_mode: GreenMode::Auto,
        ..config
    };
    assert_eq!(
        detect_row_by_row(&frame, &geometry, &auto, &layout).map(|_| ()),
        detector(ObstacleError::Stream(
            streaming::StreamError::FixedGreenOnly
        ))
    );
    // A bound below the widest line's dead threshold (green and white
    // blocks: spans with distances to decide).
    let wide_lines = ObstacleConfig {
        line_width_m: 0.4,
        ..config
    };
    let checkered = block_frame(&(0..96).map(|i| (i % 2) as u8).collect::<Vec<_>>());
    let checkered = Image::with_layout(&checkered[..], 64, 96, 3, 192).unwrap();
    assert!(matches!(
        detect_row_by_row(&checkered, &geometry, &wide_lines, &layout),
        Err(stream::StreamedError::Detector(ObstacleError::Stream(
            streaming::StreamError::Saturated { .. }
        )))
    ));
    // Short buffers are named.
    let mut bytes = vec![0u8; layout.bytes(64, 1) - 1];
    let mut words = vec![0u16; 1 << 16];
    let mut ends: Vec<streaming::ColumnEnds> = vec![streaming::ColumnEnds::new(); 64];
    assert_eq!(
        stream::StreamBuffers::split(&layout, 64, 1, &mut bytes, &mut words, &mut ends).err(),
        Some(ObstacleError::BuffersTooSmall {
            buffer: Buffer::StreamBytes,
            needed: layout.bytes(64, 1)
        })
    );
    // A source that fails, and rows of another width.
    let mut bytes = vec![0u8; layout.bytes(64, 1)];
    let mut grid = ScaleGrid::<{ ScaleGrid::<1>::nodes_needed(64, 96) }>::new();
    let mut out = Obstacles::<64, 8>::default();
    let buffers =
        stream::StreamBuffers::split(&layout, 64, 1, &mut bytes, &mut words, &mut ends).unwrap();
    let mut failing = FailingRows {
        rows: stream::ImageRows::new(&frame),
        left: 50,
    };
    let result = stream::detect_streamed(
        &mut failing,
        &geometry,
        &config,
        &layout,
        &mut grid,
        buffers,
        None,
        &mut out,
    );
    assert_eq!(result, Err(stream::StreamedError::Source("cable pulled")));
    let narrow = Image::with_layout(&pixels[..], 32, 96, 3, 192).unwrap();
    let buffers =
        stream::StreamBuffers::split(&layout, 64, 1, &mut bytes, &mut words, &mut ends).unwrap();
    let result = stream::detect_streamed(
        &mut stream::ImageRows::new(&narrow),
        &geometry,
        &config,
        &layout,
        &mut grid,
        buffers,
        None,
        &mut out,
    );
    assert_eq!(
        result,
        Err(stream::StreamedError::Detector(
            ObstacleError::FrameMismatch {
                width: 64,
                height: 96
            }
        ))
    );
}
