//! Scale map S + line-width map L per frame: the stride-32 grid with
//! fixed-point expansion against the exact per-pixel f32 path, at the paper's
//! 1440×1088 and at the co-processor's 320×240. Single thread.
//!
//! `interpolated` includes everything a frame costs when the pose changes:
//! evaluating the grid (`ScaleGrid::compute`) and filling both maps.

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use pitchvision_core::{
    CameraGeometry, Evaluation, Image, MapTransform, ScaleGrid, ScaleGridConfig,
};
use pitchvision_testkit::geometry;

fn run_interpolated(
    grid: &mut ScaleGrid<2048>,
    geometry: &CameraGeometry,
    scale: &mut [u32],
    line: &mut [u16],
) {
    let i = geometry.model().intrinsics();
    grid.compute(
        geometry,
        i.width,
        i.height,
        MapTransform::IDENTITY,
        ScaleGridConfig::default(),
    )
    .unwrap();
    grid.fill(
        &mut (
            Image::new(scale, i.width, i.height).unwrap(),
            Image::new(line, i.width, i.height).unwrap(),
        ),
        Evaluation::Interpolated,
    )
    .unwrap();
}

fn run_exact(
    grid: &ScaleGrid<2048>,
    geometry: &CameraGeometry,
    scale: &mut [u32],
    line: &mut [u16],
) {
    let i = geometry.model().intrinsics();
    grid.fill(
        &mut (
            Image::new(scale, i.width, i.height).unwrap(),
            Image::new(line, i.width, i.height).unwrap(),
        ),
        Evaluation::Exact,
    )
    .unwrap();
}

fn scale_map(c: &mut Criterion) {
    let cases = [
        ("scale_map_1440x1088", "blackfly_wide.yaml"),
        ("scale_map_320x240", "wide_320x240.yaml"),
    ];
    for (name, camera) in cases {
        let mut group = c.benchmark_group(name);
        group.sample_size(10);
        for (pose_name, pitch_deg) in [("walking", 35.0), ("horizon", 8.0)] {
            let geometry = geometry(camera, 0.55, 0.0, pitch_deg, 3.0);
            let i = *geometry.model().intrinsics();
            let pixels = (i.width * i.height) as usize;
            let (mut scale, mut line) = (vec![0u32; pixels], vec![0u16; pixels]);
            let mut grid: Box<ScaleGrid<2048>> = Box::default();
            group.bench_function(BenchmarkId::new("interpolated", pose_name), |b| {
                b.iter(|| run_interpolated(&mut grid, &geometry, &mut scale, &mut line))
            });
            group.bench_function(BenchmarkId::new("exact", pose_name), |b| {
                b.iter(|| run_exact(&grid, &geometry, &mut scale, &mut line))
            });
        }
        group.finish();
    }
}

criterion_group!(benches, scale_map);
criterion_main!(benches);
