//! The scale-map builder on arbitrary cameras, poses, map transforms and
//! grid settings: NaN, ±∞, zero and negative focal lengths, horizons
//! anywhere in (or out of) the frame.
//!
//! Input: width and height bytes (1 to 200 × 1 to 150), the geometry
//! ([`super::read_geometry`]), a flags byte (which maps the grid refines
//! for; a transform or not), the transform's scale and offsets, the line
//! width and refinement tolerance.
//!
//! Oracles:
//! - no allocation;
//! - a fill before a successful compute fails;
//! - computing and filling twice gives the same maps;
//! - for a pinhole camera (whose horizon is a straight line, so that a cell
//!   with its four corners on one side lies on that side) at least 5 cm
//!   above the field, with focal lengths of a pixel or more, mapped to
//!   itself, the interpolated maps mark exactly the pixels the exact
//!   evaluation marks as seeing no ground. Through a map transform a cell
//!   can be larger than the whole image and miss it with all four corners;
//!   a camera a hair above the field, or a focal length of 10⁻³⁰ px,
//!   underflows.

use pitchvision_core::scale_map::{
    Evaluation, GridMaps, MapTransform, ScaleGrid, ScaleGridConfig, NO_GROUND_LINE_WIDTH,
    NO_GROUND_SCALE,
};
use pitchvision_core::{Distortion, Image, ScaleMapError};

use crate::alloc_count::allocations_in;
use crate::bytes::Bytes;
use crate::{check, Violation};

const MAX_WIDTH: u32 = 200;
const MAX_HEIGHT: u32 = 150;
const MIN_HEIGHT_M: f32 = 0.05;
const NODES: usize = ScaleGrid::<1>::nodes_needed(MAX_WIDTH, MAX_HEIGHT);

/// The two maps of one fill.
#[derive(PartialEq)]
struct Maps {
    scale: Vec<u32>,
    line_width: Vec<u16>,
}

impl Maps {
    fn new(pixels: usize) -> Self {
        Self {
            scale: vec![0; pixels],
            line_width: vec![0; pixels],
        }
    }
}

/// Runs one target input.
pub fn run(data: &[u8]) -> Result<(), Violation> {
    computed(data).map(|_| ())
}

/// [`run`], and whether the grid was computed and filled (how the seeds
/// are checked to reach the fills).
pub fn computed(data: &[u8]) -> Result<bool, Violation> {
    let mut bytes = Bytes::new(data);
    let width = 1 + u32::from(bytes.byte()) % MAX_WIDTH;
    let height = 1 + u32::from(bytes.byte()) % MAX_HEIGHT;
    let flags = bytes.byte();
    let Some(geometry) = super::read_geometry(&mut bytes, width, height) else {
        return Ok(false);
    };
    let wanted = match flags % 3 {
        0 => GridMaps::Both,
        1 => GridMaps::Scale,
        _ => GridMaps::LineWidth,
    };
    let transform = if flags & 4 != 0 {
        let scale = bytes.value(0.0, 4.0);
        let (x, y) = (bytes.value(-100.0, 100.0), bytes.value(-100.0, 100.0));
        match MapTransform::new(scale, x, y) {
            Ok(transform) => transform,
            Err(_) => return Ok(false),
        }
    } else {
        MapTransform::IDENTITY
    };
    let config = ScaleGridConfig {
        maps: wanted,
        line_width_m: bytes.value(0.0, 0.3),
        refine_tolerance: bytes.value(0.0, 0.1),
        ..ScaleGridConfig::DEFAULT
    };
    let maps = wanted;
    let mut grid = Box::new(ScaleGrid::<NODES>::new());
    let pixels = (width * height) as usize;
    let mut first = Maps::new(pixels);
    let mut exact = Maps::new(pixels);
    let mut second = Maps::new(pixels);

    let (result, allocated) = allocations_in(|| {
        let before = fill_maps(
            &grid,
            &mut first,
            maps,
            width,
            height,
            Evaluation::Interpolated,
        );
        let computed = grid.compute(&geometry, width, height, transform, config);
        (before, computed)
    })?;
    check(allocated == 0, || {
        format!("compute allocated {allocated} times")
    })?;
    let (before, computed) = result;
    check(before.is_err(), || {
        "a fill before any compute succeeded".into()
    })?;
    if computed.is_err() {
        let refused = fill_maps(
            &grid,
            &mut first,
            maps,
            width,
            height,
            Evaluation::Interpolated,
        );
        check(refused.is_err(), || {
            "a fill after a failed compute succeeded".into()
        })?;
        return Ok(false);
    }
    let (fills, allocated) = allocations_in(|| {
        (
            fill_maps(
                &grid,
                &mut first,
                maps,
                width,
                height,
                Evaluation::Interpolated,
            ),
            fill_maps(&grid, &mut exact, maps, width, height, Evaluation::Exact),
        )
    })?;
    check(allocated == 0, || {
        format!("the fills allocated {allocated} times")
    })?;
    let (interpolated, exact_fill) = fills;
    if let Err(e) = interpolated.and(exact_fill) {
        return Err(Violation(format!(
            "a fill of the computed grid failed: {e}"
        )));
    }
    let recomputed = grid.compute(&geometry, width, height, transform, config);
    let refilled = fill_maps(
        &grid,
        &mut second,
        maps,
        width,
        height,
        Evaluation::Interpolated,
    );
    check(
        recomputed.is_ok() && refilled.is_ok() && first == second,
        || "computing and filling again gave other maps".into(),
    )?;
    let pinhole = matches!(geometry.model().distortion(), Distortion::None);
    let height_m = geometry.pose().camera_to_ground().translation().z;
    let intrinsics = geometry.model().intrinsics();
    let focal_px = intrinsics.fx.min(intrinsics.fy);
    if pinhole && transform == MapTransform::IDENTITY && height_m >= MIN_HEIGHT_M && focal_px >= 1.0
    {
        for (i, (&s, &e)) in first.scale.iter().zip(&exact.scale).enumerate() {
            let (x, y) = (i as u32 % width, i as u32 / width);
            check((s == NO_GROUND_SCALE) == (e == NO_GROUND_SCALE), || {
                format!(
                    "pixel ({x}, {y}): interpolated S {s}, exact {e}: they disagree on the ground"
                )
            })?;
        }
        for (i, (&l, &e)) in first.line_width.iter().zip(&exact.line_width).enumerate() {
            let (x, y) = (i as u32 % width, i as u32 / width);
            check(
                (l == NO_GROUND_LINE_WIDTH) == (e == NO_GROUND_LINE_WIDTH),
                || {
                    format!("pixel ({x}, {y}): interpolated L {l}, exact {e}: they disagree on the ground")
                },
            )?;
        }
    }
    Ok(true)
}

/// Fills the maps the grid computes (`maps`) with `evaluation`.
fn fill_maps(
    grid: &ScaleGrid<NODES>,
    out: &mut Maps,
    maps: GridMaps,
    width: u32,
    height: u32,
    evaluation: Evaluation<'_>,
) -> Result<(), ScaleMapError> {
    let scale = Image::new(&mut out.scale[..], width, height);
    let line_width = Image::new(&mut out.line_width[..], width, height);
    let (Ok(mut s), Ok(mut l)) = (scale, line_width) else {
        return Err(ScaleMapError::ZeroSize);
    };
    match maps {
        GridMaps::Both => grid.fill(&mut (&mut s, &mut l), evaluation),
        GridMaps::Scale => grid.fill(&mut s, evaluation),
        GridMaps::LineWidth => grid.fill(&mut l, evaluation),
    }
}
