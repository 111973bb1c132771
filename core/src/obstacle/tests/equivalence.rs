//! The drivers against each other and against a pixel-by-pixel reference:
//! the band against the whole frame, strips and rows against the frame
//! driver. Each property counts the cases it compared and fails below a
//! floor.

use std::vec;
use std::vec::Vec;

use super::*;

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
    colour::green_mask(frame, &config.thresholds, config.channel_order, &mut mask).unwrap();
    let (mut counts, mut row) = (vec![0u16; width as usize], vec![0u8; width as usize]);
    opening::open(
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
    workspace.detect(&mut grid, frame, geometry, config, None, &mut out)?;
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

/// A random scene of blocks and a random pose of the 64×96 camera: the
/// strategy of the equivalence properties.
fn scene() -> impl proptest::strategy::Strategy<Value = (Vec<u8>, CameraGeometry)> {
    use proptest::strategy::Strategy;
    (
        proptest::collection::vec(proptest::num::u8::ANY, 96),
        0.05f32..1.5,
        -0.9f32..0.9,
        -0.3f32..0.3,
        proptest::bool::ANY,
    )
        .prop_map(|(blocks, height, pitch, roll, wide)| {
            let geometry = CameraGeometry::new(
                camera(64, 96, wide),
                CameraPose::from_height_and_angles(height, 0.0, pitch, roll).unwrap(),
            );
            (block_frame(&blocks), geometry)
        })
}

/// Cases each equivalence property draws, and the share of them that must
/// get through to the comparison (the rest are refused alike by both sides,
/// e.g. a line too wide for the grid's map).
const CASES: u32 = 96;
const MIN_COMPARED: u32 = CASES * 8 / 10;

/// The band's survivors are the whole frame's, for horizons anywhere in
/// the frame (or outside it), lines thin or far too wide.
#[test]
fn the_band_gives_the_survivors_of_the_whole_frame() {
    let strategy = (scene(), 0.01f32..1.0, 0u32..3);
    crate::testing::run_counting(CASES, MIN_COMPARED, strategy, |case| {
        let ((frame, geometry), line_width_m, opening_radius) = case;
        let frame = Image::with_layout(&frame[..], 64, 96, 3, 192).unwrap();
        let config = ObstacleConfig {
            line_width_m,
            opening_radius,
            ..ObstacleConfig::default()
        };
        // A line wider than the map's range is an error of the grid, the
        // same for both.
        let Ok((survivors, _)) = band_survivors(&frame, &geometry, &config) else {
            return Ok(false);
        };
        proptest::prop_assert!(survivors == whole_frame_survivors(&frame, &geometry, &config));
        Ok(true)
    });
}

/// The detector in `strips` strips (one after the other): labels, opened
/// mask, points, clusters and objects, as [`band_survivors`] reads them.
#[allow(clippy::type_complexity)]
fn detect_both_ways(
    frame: &Image<&[u8], u8>,
    geometry: &CameraGeometry,
    config: &ObstacleConfig,
    (strips, shares): (usize, Option<&[u32]>),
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
        // Scratch for any shares: each strip may get the whole frame.
        let strip_rows = match shares {
            Some(_) => height,
            None => height.div_ceil(strips as u32),
        };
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
                shares,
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

/// In any number of strips, of equal or any other shares of the rows, the
/// detector finds what it finds in one pass:
/// the same survivors and cluster labels, the same opened mask, the same
/// points in the same order, clusters and objects.
#[test]
fn strips_give_the_serial_result() {
    let shares = proptest::option::of(proptest::collection::vec(0u32..4, 6));
    let strategy = (scene(), 0.01f32..1.0, 0u32..3, 1usize..7, shares);
    crate::testing::run_counting(CASES, MIN_COMPARED, strategy, |case| {
        let ((frame, geometry), line_width_m, opening_radius, strips, shares) = case;
        let frame = Image::with_layout(&frame[..], 64, 96, 3, 192).unwrap();
        let config = ObstacleConfig {
            line_width_m,
            opening_radius,
            ..ObstacleConfig::default()
        };
        let split = (strips, shares.as_deref());
        let Ok([serial, in_strips]) = detect_both_ways(&frame, &geometry, &config, split) else {
            return Ok(false);
        };
        proptest::prop_assert!(serial.0 == in_strips.0, "labels");
        proptest::prop_assert!(serial.1 == in_strips.1, "opened mask");
        proptest::prop_assert_eq!(&serial.2.points, &in_strips.2.points);
        proptest::prop_assert_eq!(serial.2.clusters, in_strips.2.clusters);
        proptest::prop_assert_eq!(&serial.2.objects, &in_strips.2.objects);
        proptest::prop_assert_eq!(serial.2.band_start_row, in_strips.2.band_start_row);
        Ok(true)
    });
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
        shares: None,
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
pub(super) fn detect_row_by_row(
    frame: &Image<&[u8], u8>,
    geometry: &CameraGeometry,
    config: &ObstacleConfig,
    layout: &rows::RowsLayout,
) -> Result<Obstacles<256, 8>, RowsError<rows::PastLastRow>> {
    let width = frame.width();
    let mut bytes = vec![0u8; layout.bytes(width, config.opening_radius)];
    let mut words = vec![0u16; layout.words(width, 1024)];
    let mut ends: Vec<ColumnEnds> = vec![ColumnEnds::new(); width as usize];
    let buffers = rows::RowsBuffers::split(
        layout,
        width,
        config.opening_radius,
        &mut bytes,
        &mut words,
        &mut ends,
    )?;
    let mut grid = ScaleGrid::<{ ScaleGrid::<1>::nodes_needed(64, 96) }>::new();
    let mut out = Obstacles::<256, 8>::default();
    let mut rows = rows::ImageRows::new(frame);
    rows::detect_rows(
        &mut rows, geometry, config, layout, &mut grid, buffers, None, &mut out,
    )?;
    Ok(out)
}

/// A row driver's bound above any distance of a 64×96 frame (1/5 px).
const BEYOND_EVERY_DISTANCE: u16 = 5 * (64 + 96) + 10;

/// Row by row, with any strip height and bound, the detector finds what it
/// finds on the whole frame: the same points in the same order, clusters
/// and objects. Where it refuses a line too wide for the bound, the same
/// frame with a bound beyond every distance must give the whole frame's
/// result (a foot with no green pixel below it at all stays refused); both
/// kinds of case must occur.
#[test]
fn rows_give_the_whole_frames_result() {
    let refused = core::cell::Cell::new(0u32);
    let strategy = (
        scene(),
        (0.01f32..0.3, 0u32..3, 1u32..3),
        1u32..40,
        30u16..400,
    );
    let cases = 160;
    crate::testing::run_counting(cases, cases * 8 / 10, strategy, |case| {
        let ((frame, geometry), (line_width_m, opening_radius, column_step), strip_rows, bound) =
            case;
        let frame = Image::with_layout(&frame[..], 64, 96, 3, 192).unwrap();
        let config = ObstacleConfig {
            line_width_m,
            opening_radius,
            column_step,
            ..ObstacleConfig::default()
        };
        let Ok([whole, _]) = detect_both_ways(&frame, &geometry, &config, (1, None)) else {
            return Ok(false);
        };
        let mut layout = rows::RowsLayout { strip_rows, bound };
        let by_rows = match detect_row_by_row(&frame, &geometry, &config, &layout) {
            Err(RowsError::Detector(ObstacleError::Saturated { .. })) => {
                refused.set(refused.get() + 1);
                layout.bound = BEYOND_EVERY_DISTANCE;
                detect_row_by_row(&frame, &geometry, &config, &layout)
            }
            result => result,
        };
        let by_rows = match by_rows {
            Ok(by_rows) => by_rows,
            // No green pixel within any bound of the foot (a frame with
            // hardly any field): refused at every bound.
            Err(RowsError::Detector(ObstacleError::Saturated { .. })) => return Ok(false),
            Err(error) => {
                return Err(proptest::test_runner::TestCaseError::fail(std::format!(
                    "{error}"
                )))
            }
        };
        proptest::prop_assert_eq!(&by_rows.points, &whole.2.points);
        proptest::prop_assert_eq!(by_rows.clusters, whole.2.clusters);
        proptest::prop_assert_eq!(&by_rows.objects, &whole.2.objects);
        proptest::prop_assert_eq!(by_rows.dropped_points, whole.2.dropped_points);
        Ok(true)
    });
    assert!(refused.get() > 0, "no case met the bound");
}
