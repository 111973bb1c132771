//! The frame driver: the whole frame in memory, every stage on one thread
//! over the band of rows that can see the ground (the shared back half,
//! `super::pass`, with the serial pixel stages).

use super::{pass, Buffers};
use crate::image::Image;
use crate::obstacle::{ObstacleConfig, ObstacleError, Obstacles, Stage};
use crate::projection::CameraGeometry;
use crate::scale_map::ScaleGrid;

/// Runs the whole pipeline on one frame. `grid` is the scale-grid workspace
/// that produces the line-width map. The stage images stay in `buffers`
/// afterwards (opened mask, distance, labels).
pub fn detect<CF, const NODES: usize, const N: usize, const K: usize>(
    frame: &Image<CF, u8>,
    geometry: &CameraGeometry,
    config: &ObstacleConfig,
    grid: &mut ScaleGrid<NODES>,
    buffers: Buffers<'_>,
    out: &mut Obstacles<N, K>,
) -> Result<(), ObstacleError>
where
    CF: AsRef<[u8]> + Sync,
{
    detect_observed(frame, geometry, config, grid, buffers, out, |_| {})
}

/// [`detect`], calling `stage_done` as each stage finishes (the host times
/// stages with it; the core has no clock). A frame the band cannot decide
/// runs again whole, so the green filter to the line removal are then
/// reported twice.
pub fn detect_observed<CF, const NODES: usize, const N: usize, const K: usize>(
    frame: &Image<CF, u8>,
    geometry: &CameraGeometry,
    config: &ObstacleConfig,
    grid: &mut ScaleGrid<NODES>,
    buffers: Buffers<'_>,
    out: &mut Obstacles<N, K>,
    stage_done: impl FnMut(Stage),
) -> Result<(), ObstacleError>
where
    CF: AsRef<[u8]> + Sync,
{
    pass::run(
        frame, geometry, config, grid, buffers, None, out, stage_done,
    )
}
