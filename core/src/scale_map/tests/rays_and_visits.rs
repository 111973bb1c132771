//! The ray table and the span and row visits, against the filled maps.

use super::*;

#[test]
fn a_ray_table_gives_the_undistorted_maps() {
    // Horizon in view (refined cells), a letterbox-like transform: S and L
    // from the table agree with the undistorting fill within the
    // undistortion tolerance; a table of another map is refused.
    let geometry = CameraGeometry::new(small_wide_camera(), pose(0.5, 4.0, 3.0));
    let (w, h) = (208, 160);
    let transform = MapTransform::new(640.0 / 208.0, 1.0, 2.0).unwrap();
    let model = *geometry.model();
    let table =
        RayTable::build(&model, w, h, transform, vec![Vec2::ZERO; (w * h) as usize]).unwrap();
    for maps in [GridMaps::Scale, GridMaps::LineWidth] {
        let config = ScaleGridConfig {
            maps,
            ..ScaleGridConfig::default()
        };
        let mut grid = Grid::new();
        grid.compute(&geometry, w, h, transform, config).unwrap();
        assert!(grid.cell_counts().refined > 0);
        let close = |a: f32, b: f32| (a - b).abs() <= 1e-4 * b.abs() + 1.5 / 64.0;
        if maps == GridMaps::Scale {
            let (mut with, mut without) =
                (vec![0u32; (w * h) as usize], vec![0u32; (w * h) as usize]);
            grid.fill(
                &mut Image::new(&mut without[..], w, h).unwrap(),
                Evaluation::Interpolated,
            )
            .unwrap();
            grid.fill(
                &mut Image::new(&mut with[..], w, h).unwrap(),
                Evaluation::InterpolatedWithRays(&table.view()),
            )
            .unwrap();
            for (a, b) in with.iter().zip(&without) {
                match (scale_px_per_m(*a), scale_px_per_m(*b)) {
                    (Some(a), Some(b)) => assert!(close(a, b), "{a} {b}"),
                    (a, b) => assert_eq!(a.is_some(), b.is_some()),
                }
            }
        } else {
            let mut without = vec![0u16; (w * h) as usize];
            grid.fill(
                &mut Image::new(&mut without[..], w, h).unwrap(),
                Evaluation::Interpolated,
            )
            .unwrap();
            let mut with = vec![0u16; (w * h) as usize];
            let view = table.view();
            let mut image = Image::new(&mut with[..], w, h).unwrap();
            grid.visit_line_width(
                &mut image,
                Some(&view),
                |_, _, _| false,
                |span, _, _, line| {
                    if let LineWidthRow::Linear(row) = line {
                        for (j, value) in span.iter_mut().enumerate() {
                            *value = row.value(j as u32);
                        }
                    } else if line == LineWidthRow::Sky {
                        span.fill(NO_GROUND_LINE_WIDTH);
                    }
                },
            )
            .unwrap();
            for (a, b) in with.iter().zip(&without) {
                match (line_width_px(*a), line_width_px(*b)) {
                    (Some(a), Some(b)) => assert!(close(a, b), "{a} {b}"),
                    (a, b) => assert_eq!(a.is_some(), b.is_some()),
                }
            }
        }
    }
    let other = RayTable::build(
        &model,
        w,
        h,
        MapTransform::IDENTITY,
        vec![Vec2::ZERO; (w * h) as usize],
    )
    .unwrap();
    let mut grid = Grid::new();
    let config = ScaleGridConfig {
        maps: GridMaps::Scale,
        ..ScaleGridConfig::default()
    };
    grid.compute(&geometry, w, h, transform, config).unwrap();
    let mut out = vec![0u32; (w * h) as usize];
    assert_eq!(
        grid.fill(
            &mut Image::new(&mut out[..], w, h).unwrap(),
            Evaluation::InterpolatedWithRays(&other.view())
        ),
        Err(ScaleMapError::RaysForOtherMap)
    );
    assert_eq!(
        RayTable::build(&model, w, h, transform, vec![Vec2::ZERO; 10]).err(),
        Some(ScaleMapError::RayStorageTooSmall {
            needed: (w * h) as usize
        })
    );
}

#[test]
fn kept_rays_give_the_maps_of_a_fresh_grid() {
    // One grid through three poses and a camera change, against a new
    // grid for each: the maps must be the same bit for bit.
    let wide = small_wide_camera();
    let steps = [
        (wide, pose(0.5, 12.0, 4.0)),
        (wide, pose(0.45, 6.0, -3.0)),
        (fisheye(), pose(0.5, 20.0, 5.0)),
        (wide, pose(0.55, 30.0, 1.0)),
    ];
    let mut kept = Grid::new();
    for (camera, camera_pose) in steps {
        let geometry = CameraGeometry::new(camera, camera_pose);
        let config = ScaleGridConfig::default();
        let mut fresh = Grid::new();
        for grid in [&mut kept, &mut fresh] {
            grid.compute(&geometry, 640, 480, MapTransform::IDENTITY, config)
                .unwrap();
        }
        assert_eq!(kept.cell_counts(), fresh.cell_counts());
        assert!(maps(&kept, false) == maps(&fresh, false));
    }
}

#[test]
fn visiting_sees_the_filled_line_width_map() {
    // Horizon in view (plain, refined and sky cells), an odd size whose
    // last cells are partial, and a fisheye; every pixel visited once.
    let cases = [
        (small_wide_camera(), pose(0.5, 4.0, 3.0), 640, 480),
        (small_wide_camera(), pose(0.5, 12.0, -6.0), 333, 250),
        (fisheye(), pose(0.5, 20.0, 5.0), 1440, 1088),
    ];
    for (camera, camera_pose, width, height) in cases {
        let geometry = CameraGeometry::new(camera, camera_pose);
        let mut grid = Grid::new();
        let config = ScaleGridConfig::default();
        grid.compute(&geometry, width, height, MapTransform::IDENTITY, config)
            .unwrap();
        let counts = grid.cell_counts();
        let mut filled = vec![0u16; (width * height) as usize];
        grid.fill(
            &mut Image::new(&mut filled[..], width, height).unwrap(),
            Evaluation::Interpolated,
        )
        .unwrap();
        let mut visited = vec![7u16; filled.len()];
        let mut seen = vec![0u8; filled.len()];
        let mut image = Image::new(&mut visited[..], width, height).unwrap();
        // Every third cell is taken whole (its pixels marked); the rest
        // are visited span by span.
        const TAKEN: u16 = 9999;
        let mut taken = vec![false; filled.len()];
        let take = |image: &mut Image<&mut [u16], u16>, xs: Range<u32>, ys: Range<u32>| {
            if (xs.start / GRID_STRIDE_PX + ys.start / GRID_STRIDE_PX) % 3 != 0 {
                return false;
            }
            for y in ys {
                for x in xs.clone() {
                    image.row_mut(y)[x as usize] = TAKEN;
                    taken[(y * width + x) as usize] = true;
                }
            }
            true
        };
        grid.visit_line_width(&mut image, None, take, |span, y, x_start, line| {
            for (j, value) in span.iter_mut().enumerate() {
                *value = match line {
                    LineWidthRow::Sky => NO_GROUND_LINE_WIDTH,
                    LineWidthRow::Stored => *value,
                    LineWidthRow::Linear(row) => row.value(j as u32),
                };
                seen[(y * width + x_start) as usize + j] += 1;
            }
            if let LineWidthRow::Linear(row) = line {
                let (low, high) = row.bounds(span.len() as u32);
                assert!(span.iter().all(|v| (low..=high).contains(v)));
            }
        })
        .unwrap();
        // Every pixel is either taken or visited once.
        assert!(seen.iter().zip(&taken).all(|(&n, &t)| n == u8::from(!t)));
        let expected: Vec<u16> = filled
            .iter()
            .zip(&taken)
            .map(|(&value, &t)| if t { TAKEN } else { value })
            .collect();
        assert_eq!(visited, expected, "{width}x{height} {counts:?}");
    }
}

#[test]
fn visiting_rows_gives_the_whole_maps_rows() {
    // Windows of 1 to 45 rows, not aligned with the cells: each window's
    // values (spans written as the whole visit writes them) equal the
    // filled map's rows; every pixel of the window visited once; windows
    // that do not fit the map are refused.
    let cases = [
        (small_wide_camera(), pose(0.5, 4.0, 3.0), 640, 480),
        (fisheye(), pose(0.5, 20.0, 5.0), 333, 250),
    ];
    for (camera, camera_pose, width, height) in cases {
        let geometry = CameraGeometry::new(camera, camera_pose);
        let mut grid = Grid::new();
        grid.compute(
            &geometry,
            width,
            height,
            MapTransform::IDENTITY,
            ScaleGridConfig::default(),
        )
        .unwrap();
        let mut filled = vec![0u16; (width * height) as usize];
        grid.fill(
            &mut Image::new(&mut filled[..], width, height).unwrap(),
            Evaluation::Interpolated,
        )
        .unwrap();
        for window_rows in [1, 7, 32, 45] {
            let mut start = 0;
            while start < height {
                let end = (start + window_rows).min(height);
                let mut window = vec![7u16; (width * (end - start)) as usize];
                let mut seen = vec![0u8; window.len()];
                let mut image = Image::new(&mut window[..], width, end - start).unwrap();
                grid.visit_line_width_rows(
                    start..end,
                    &mut image,
                    None,
                    |_, _, _| false,
                    |span, y, x_start, line| {
                        assert!((start..end).contains(&y));
                        for (j, value) in span.iter_mut().enumerate() {
                            *value = match line {
                                LineWidthRow::Sky => NO_GROUND_LINE_WIDTH,
                                LineWidthRow::Stored => *value,
                                LineWidthRow::Linear(row) => row.value(j as u32),
                            };
                            seen[((y - start) * width + x_start) as usize + j] += 1;
                        }
                    },
                )
                .unwrap();
                assert!(seen.iter().all(|&n| n == 1));
                let rows = &filled[(start * width) as usize..(end * width) as usize];
                assert!(window == rows, "rows {start}..{end} of {width}x{height}");
                start = end;
            }
        }
        let mut short = vec![0u16; width as usize];
        let mut image = Image::new(&mut short[..], width, 1).unwrap();
        for rows in [0..2, height..height + 1, 3..3] {
            let result = grid.visit_line_width_rows(
                rows,
                &mut image,
                None,
                |_, _, _| false,
                |_, _, _, _| {},
            );
            assert!(matches!(result, Err(ScaleMapError::SizeMismatch { .. })));
        }
    }
}
