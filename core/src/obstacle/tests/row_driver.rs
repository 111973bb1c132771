//! The row driver's refusals: what it cannot do exactly, it refuses.

use std::vec;
use std::vec::Vec;

use super::equivalence::detect_row_by_row;
use super::*;

/// A source that fails after some rows.
struct FailingRows<'a> {
    rows: rows::ImageRows<'a, &'a [u8]>,
    left: u32,
}

impl rows::LineSource for FailingRows<'_> {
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
    let layout = rows::RowsLayout {
        strip_rows: 8,
        bound: 60,
    };
    let config = ObstacleConfig::default();
    let detector = |e: ObstacleError| Err(RowsError::Detector(e));
    // The field model needs its storage.
    let auto = ObstacleConfig {
        green_mode: GreenMode::Auto,
        ..config
    };
    assert_eq!(
        detect_row_by_row(&frame, &geometry, &auto, &layout).map(|_| ()),
        detector(ObstacleError::NoFieldModel)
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
        Err(RowsError::Detector(ObstacleError::Saturated { .. }))
    ));
    // Short buffers are named.
    let mut bytes = vec![0u8; layout.bytes(64, 1) - 1];
    let mut words = vec![0u16; 1 << 16];
    let mut ends: Vec<ColumnEnds> = vec![ColumnEnds::new(); 64];
    assert_eq!(
        rows::RowsBuffers::split(&layout, 64, 1, &mut bytes, &mut words, &mut ends).err(),
        Some(ObstacleError::BuffersTooSmall {
            buffer: Buffer::RowsBytes,
            needed: layout.bytes(64, 1)
        })
    );
    // A source that fails, and rows of another width.
    let mut bytes = vec![0u8; layout.bytes(64, 1)];
    let mut grid = ScaleGrid::<{ ScaleGrid::<1>::nodes_needed(64, 96) }>::new();
    let mut out = Obstacles::<64, 8>::default();
    let buffers =
        rows::RowsBuffers::split(&layout, 64, 1, &mut bytes, &mut words, &mut ends).unwrap();
    let mut failing = FailingRows {
        rows: rows::ImageRows::new(&frame),
        left: 50,
    };
    let result = rows::detect_rows(
        &mut failing,
        &geometry,
        &config,
        &layout,
        &mut grid,
        buffers,
        None,
        &mut out,
    );
    assert_eq!(result, Err(RowsError::Source("cable pulled")));
    let narrow = Image::with_layout(&pixels[..], 32, 96, 3, 192).unwrap();
    // Rows of another width are refused wherever they are read: narrow rows
    // and wider rows (never read in part) in the band, and narrow rows
    // above it, which a camera that sees no ground reads and drops.
    let wide_pixels = vec![0u8; 66 * 3 * 96];
    let wide = Image::with_layout(&wide_pixels[..], 66, 96, 3, 198).unwrap();
    let sky = CameraGeometry::new(
        camera(64, 96, false),
        CameraPose::from_height_and_angles(0.5, 0.0, -1.2, 0.0).unwrap(),
    );
    for (rows_frame, geometry) in [(&narrow, &geometry), (&wide, &geometry), (&narrow, &sky)] {
        let buffers =
            rows::RowsBuffers::split(&layout, 64, 1, &mut bytes, &mut words, &mut ends).unwrap();
        let result = rows::detect_rows(
            &mut rows::ImageRows::new(rows_frame),
            geometry,
            &config,
            &layout,
            &mut grid,
            buffers,
            None,
            &mut out,
        );
        assert_eq!(
            result,
            Err(RowsError::Detector(ObstacleError::FrameMismatch {
                width: 64,
                height: 96
            })),
            "{} px rows",
            rows_frame.width()
        );
    }
}
