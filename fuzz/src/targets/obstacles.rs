//! The core obstacle pipeline on arbitrary frames, cameras, poses and
//! configs, through its three drivers: the whole frame, strips (run one
//! after the other) and rows (streamed, no frame buffer).
//!
//! Input: a flags byte (bit 0 the field model, bit 1 BGR, bit 2 a camera
//! one pixel wider than the frame, bits 3–4 the strips, bits 5–6 the rows'
//! strip height), width and height bytes (4 to 64 × 4 to 48), the geometry
//! ([`super::read_geometry`]), the opening radius and column step bytes,
//! line width, margin, junction factor and range values, then the pixels
//! (repeated to fill the frame; black without any).
//!
//! Oracles:
//! - no driver allocates;
//! - with fixed thresholds all three give the same points, objects,
//!   clusters and free space, or all three fail, but for the rows
//!   driver's documented refusal of lines wider than its distance bound
//!   (`Saturated`); with the field model the frame and strips drivers agree
//!   (the rows driver filters with the model of the frame before, so it
//!   differs by design);
//! - every point lies inside the frame, with finite ground coordinates,
//!   distance and bearing; no free-space bin is NaN; the band starts
//!   inside the frame.

use pitchvision_core::obstacle::drivers::rows::{ImageRows, RowsBuffers, RowsLayout};
use pitchvision_core::obstacle::drivers::strips::{
    strip_scratch_bytes, strip_scratch_words, Sequential, StripScratch,
};
use pitchvision_core::obstacle::stages::field_model::FieldModelStorage;
use pitchvision_core::obstacle::stages::row_clusters::ColumnEnds;
use pitchvision_core::obstacle::{
    detect_in_strips, detect_observed, detect_rows, BufferSlices, Buffers, GreenMode,
    ObstacleConfig, ObstacleError, Obstacles, RowsError, Strips,
};
use pitchvision_core::scale_map::ScaleGrid;
use pitchvision_core::{CameraGeometry, ChannelOrder, Image, ImageError};

use crate::alloc_count::allocations_in;
use crate::bytes::Bytes;
use crate::{check, Violation};

/// The largest frame.
pub const MAX_WIDTH: u32 = 64;
/// The largest frame.
pub const MAX_HEIGHT: u32 = 48;
const NODES: usize = ScaleGrid::<1>::nodes_needed(MAX_WIDTH + 1, MAX_HEIGHT);
const CELLS: usize = 2048;
const LABELS: usize = 1024;
type Found = Obstacles<256, 36>;

/// What the harness reads besides the geometry.
struct Case {
    width: u32,
    height: u32,
    config: ObstacleConfig,
    strips: usize,
    strip_rows: u32,
    pixels: Vec<u8>,
}

fn read_case(bytes: &mut Bytes<'_>) -> (Case, Option<CameraGeometry>) {
    let flags = bytes.byte();
    let width = 4 + u32::from(bytes.byte()) % (MAX_WIDTH - 3);
    let height = 4 + u32::from(bytes.byte()) % (MAX_HEIGHT - 3);
    let camera_width = width + u32::from(flags & 4 != 0);
    let geometry = super::read_geometry(bytes, camera_width, height);
    let defaults = ObstacleConfig::default();
    let config = ObstacleConfig {
        green_mode: if flags & 1 != 0 {
            GreenMode::Auto
        } else {
            GreenMode::Fixed
        },
        channel_order: if flags & 2 != 0 {
            ChannelOrder::Bgr
        } else {
            ChannelOrder::Rgb
        },
        opening_radius: u32::from(bytes.byte() % 4),
        column_step: 1 + u32::from(bytes.byte() % 4),
        line_width_m: bytes.value(0.0, 0.3),
        line_margin_px: bytes.value(-1.0, 4.0),
        junction_factor: bytes.value(0.0, 3.0),
        max_range_m: bytes.value(0.0, 20.0),
        ..defaults
    };
    let strips = 1 + usize::from((flags >> 3) & 3);
    let strip_rows = [1, 4, 16, 48][usize::from((flags >> 5) & 3)];
    let rest = bytes.rest();
    let len = (width * height * 3) as usize;
    let pixels = if rest.is_empty() {
        vec![0; len]
    } else {
        rest.iter().copied().cycle().take(len).collect()
    };
    let case = Case {
        width,
        height,
        config,
        strips,
        strip_rows,
        pixels,
    };
    (case, geometry)
}

/// The RGB view of a case's pixels.
fn rgb_view(pixels: &[u8], width: u32, height: u32) -> Result<Image<&[u8], u8>, ImageError> {
    Image::with_layout(pixels, width, height, 3, 3 * width as usize)
}

/// The frame driver's storage.
struct FrameStorage {
    mask: Vec<u8>,
    temp: Vec<u8>,
    distance: Vec<u16>,
    labels: Vec<u16>,
    counts: Vec<u16>,
    row: Vec<u8>,
    parents: Vec<u16>,
    seen: Vec<u16>,
    model: Box<FieldModelStorage<CELLS>>,
}

impl FrameStorage {
    fn new(width: u32, height: u32) -> Self {
        let pixels = (width * height) as usize;
        Self {
            mask: vec![0; pixels],
            temp: vec![0; pixels],
            distance: vec![0; pixels],
            labels: vec![0; pixels],
            counts: vec![0; width as usize],
            row: vec![0; width as usize],
            parents: vec![0; LABELS],
            seen: vec![0; LABELS],
            model: Box::new(FieldModelStorage::new()),
        }
    }

    fn buffers(&mut self, width: u32, height: u32) -> Result<Buffers<'_>, Violation> {
        let slices = BufferSlices {
            mask: &mut self.mask,
            temp: &mut self.temp,
            distance: &mut self.distance,
            labels: &mut self.labels,
            counts: &mut self.counts,
            row: &mut self.row,
            parents: &mut self.parents,
            seen: &mut self.seen,
        };
        let mut buffers = Buffers::new(width, height, slices)
            .map_err(|e| Violation(format!("buffers sized for the frame refused: {e}")))?;
        buffers.field_model = Some(self.model.parts());
        Ok(buffers)
    }
}

/// One strip's storage.
struct StripStorage {
    mask: Vec<u8>,
    temp: Vec<u8>,
    distance: Vec<u16>,
    counts: Vec<u16>,
    row: Vec<u8>,
}

/// The obstacle points the frame driver finds on one target input; `None`
/// where its geometry is refused or the driver fails (how the seeds are
/// checked to reach the pipeline's end).
pub fn points_found(data: &[u8]) -> Option<usize> {
    let (case, geometry) = read_case(&mut Bytes::new(data));
    let (width, height) = (case.width, case.height);
    let frame = rgb_view(&case.pixels, width, height).ok()?;
    let mut grid = Box::new(ScaleGrid::<NODES>::new());
    let mut storage = FrameStorage::new(width, height);
    let mut found = Box::new(Found::new());
    let buffers = storage.buffers(width, height).ok()?;
    detect_observed(
        &frame,
        &geometry?,
        &case.config,
        &mut *grid,
        buffers,
        &mut found,
        |_| {},
    )
    .ok()?;
    Some(found.points.len())
}

/// Runs one target input.
pub fn run(data: &[u8]) -> Result<(), Violation> {
    let mut bytes = Bytes::new(data);
    let (case, geometry) = read_case(&mut bytes);
    let Some(geometry) = geometry else {
        return Ok(());
    };
    let Case {
        width,
        height,
        config,
        strips,
        strip_rows,
        pixels,
    } = case;
    let frame = rgb_view(&pixels, width, height)
        .map_err(|e| Violation(format!("frame view refused: {e}")))?;
    let mut grid = Box::new(ScaleGrid::<NODES>::new());

    // The frame driver.
    let mut storage = FrameStorage::new(width, height);
    let mut whole = Box::new(Found::new());
    let buffers = storage.buffers(width, height)?;
    let (whole_result, allocated) = allocations_in(|| {
        detect_observed(
            &frame,
            &geometry,
            &config,
            &mut *grid,
            buffers,
            &mut whole,
            |_| {},
        )
    })?;
    check(allocated == 0, || {
        format!("the frame driver allocated {allocated} times")
    })?;

    // The strips driver, one strip after the other.
    let mut strip_storage: Vec<StripStorage> = (0..strips)
        .map(|_| StripStorage {
            mask: vec![0; strip_scratch_bytes(width, height, config.opening_radius)],
            temp: vec![0; strip_scratch_bytes(width, height, config.opening_radius)],
            distance: vec![0; strip_scratch_words(width, height)],
            counts: vec![0; width as usize],
            row: vec![0; width as usize],
        })
        .collect();
    let mut scratch: Vec<StripScratch<'_>> = strip_storage
        .iter_mut()
        .map(|s| StripScratch {
            mask: &mut s.mask,
            temp: &mut s.temp,
            distance: &mut s.distance,
            counts: &mut s.counts,
            row: &mut s.row,
        })
        .collect();
    let mut strip_frame = FrameStorage::new(width, height);
    let mut in_strips = Box::new(Found::new());
    let buffers = strip_frame.buffers(width, height)?;
    let (strips_result, allocated) = allocations_in(|| {
        let strips = Strips {
            scratch: &mut scratch,
            runner: &mut Sequential,
            shares: None,
        };
        detect_in_strips(
            &frame,
            &geometry,
            &config,
            &mut *grid,
            buffers,
            strips,
            &mut in_strips,
            |_| {},
        )
    })?;
    check(allocated == 0, || {
        format!("the strips driver allocated {allocated} times")
    })?;
    check(whole_result == strips_result, || {
        format!("frame driver {whole_result:?}, strips driver {strips_result:?}")
    })?;

    // The rows driver.
    let layout = RowsLayout {
        strip_rows,
        bound: 400,
    };
    let mut row_bytes = vec![0u8; layout.bytes(width, config.opening_radius)];
    let mut row_words = vec![0u16; layout.words(width, LABELS)];
    let mut ends: Vec<ColumnEnds> = vec![ColumnEnds::new(); width as usize];
    let mut row_model = Box::new(FieldModelStorage::<CELLS>::new());
    let mut streamed = Box::new(Found::new());
    let mut buffers = RowsBuffers::split(
        &layout,
        width,
        config.opening_radius,
        &mut row_bytes,
        &mut row_words,
        &mut ends,
    )
    .map_err(|e| Violation(format!("row buffers sized by the layout refused: {e}")))?;
    buffers.field_model = Some(row_model.parts());
    let (rows_result, allocated) = allocations_in(|| {
        detect_rows(
            &mut ImageRows::new(&frame),
            &geometry,
            &config,
            &layout,
            &mut *grid,
            buffers,
            None,
            &mut streamed,
        )
    })?;
    check(allocated == 0, || {
        format!("the rows driver allocated {allocated} times")
    })?;

    if whole_result.is_err() {
        if config.green_mode == GreenMode::Fixed {
            check(rows_result.is_err(), || {
                format!("frame driver {whole_result:?}, rows driver succeeded")
            })?;
        }
        return Ok(());
    }
    inside(&whole, width, height, "frame")?;
    same(&whole, &in_strips, "strips", true)?;
    // The rows driver refuses a frame whose lines are wider than its
    // distance bound allows (`Saturated`: it cannot run the frame again
    // whole, so it never answers inexactly); any other failure is a fault.
    let refused = matches!(
        rows_result,
        Err(RowsError::Detector(ObstacleError::Saturated { .. }))
    );
    if config.green_mode == GreenMode::Fixed && !refused {
        check(rows_result.is_ok(), || {
            format!("frame driver succeeded, rows driver {rows_result:?}")
        })?;
        same(&whole, &streamed, "rows", false)?;
    } else if rows_result.is_ok() {
        inside(&streamed, width, height, "rows")?;
    }
    Ok(())
}

/// The outputs two drivers must share.
fn same(whole: &Found, other: &Found, driver: &str, band: bool) -> Result<(), Violation> {
    let differs = |what: &str| {
        Violation(format!(
            "the {driver} driver's {what} differ from the frame driver's"
        ))
    };
    if whole.points != other.points || whole.dropped_points != other.dropped_points {
        return Err(differs("points"));
    }
    if whole.objects != other.objects || whole.dropped_objects != other.dropped_objects {
        return Err(differs("objects"));
    }
    if whole.clusters != other.clusters {
        return Err(differs("clusters"));
    }
    if whole.free_space != other.free_space {
        return Err(differs("free space bins"));
    }
    if band && (whole.band_start_row != other.band_start_row || whole.green != other.green) {
        return Err(differs("band and field colour"));
    }
    Ok(())
}

/// Points inside the frame and finite; no NaN anywhere in the output.
fn inside(found: &Found, width: u32, height: u32, driver: &str) -> Result<(), Violation> {
    check(found.band_start_row <= height, || {
        format!(
            "{driver}: band starts at row {} of {height}",
            found.band_start_row
        )
    })?;
    for p in &found.points {
        let (x, y) = (p.pixel.x(), p.pixel.y());
        check(
            (0.0..=(width - 1) as f32).contains(&x) && (0.0..=(height - 1) as f32).contains(&y),
            || format!("{driver}: point pixel ({x}, {y}) outside {width}×{height}"),
        )?;
        let values = [p.ground.x(), p.ground.y(), p.distance_m, p.bearing_rad];
        check(values.iter().all(|v| v.is_finite()), || {
            format!("{driver}: point at ({x}, {y}) has a non-finite value: {values:?}")
        })?;
    }
    for o in &found.objects {
        let values = [
            o.nearest.x(),
            o.nearest.y(),
            o.nearest_m,
            o.bearing_rad.0,
            o.bearing_rad.1,
            o.width_m,
        ];
        check(values.iter().all(|v| v.is_finite()), || {
            format!(
                "{driver}: object {} has a non-finite value: {values:?}",
                o.cluster
            )
        })?;
    }
    check(
        !found.free_space.nearest_m.iter().any(|v| v.is_nan()),
        || format!("{driver}: a free-space bin is NaN"),
    )
}
