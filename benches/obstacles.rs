//! The obstacle pipeline per stage and whole, single thread, at the paper's
//! 1440×1088 and the co-processor's 320×240, on frames rendered by the test
//! renderer (box obstacles on the marked field, wide-angle lens); at
//! 320×240 also row by row, as the co-processor runs it. The colour stage
//! both ways: the lookup table of fixed thresholds (`green_filter_lut`) and
//! the field model of the tools' default (`green_filter_model`, with the
//! field's lookup table as on the host; `green_filter_model_seed_table`
//! without it), and the whole pipeline with each.

use criterion::{criterion_group, criterion_main, Criterion};
use pitchvision_core::obstacle::drivers::rows::{ImageRows, RowsWorkspace320x240};
use pitchvision_core::obstacle::stages::colour::{
    green_mask, green_mask_lut, GreenLut, GreenThresholds, LutTest, LUT_WORDS,
};
use pitchvision_core::obstacle::stages::distance::distance_transform;
use pitchvision_core::obstacle::stages::field_model::{
    FieldLutStorage, FieldModelStorage, HOST_CELLS,
};
use pitchvision_core::obstacle::stages::opening::{open, Element, MorphologyScratch};
use pitchvision_core::obstacle::{Grid320x240, ObstacleConfig};
use pitchvision_core::{CameraGeometry, Image, MapTransform};
use pitchvision_host::maps::HostScaleGrid;
use pitchvision_host::obstacles::{HostObstacles, ObstacleRunner};
use pitchvision_testkit::geometry;
use pitchvision_testkit::scene::{render_blocks, Block};

fn blocks() -> Vec<Block> {
    vec![
        Block::square(0.9, 0.2, 0.3, 0.7, [20, 20, 25]),
        Block::square(1.7, 0.9, 0.35, 0.9, [220, 220, 225]),
        Block::square(2.3, -0.4, 0.12, 0.12, [235, 235, 235]),
    ]
}

fn obstacles(c: &mut Criterion) {
    let blocks = blocks();
    for (name, camera) in [
        ("1440x1088", "blackfly_wide.yaml"),
        ("320x240", "wide_320x240.yaml"),
    ] {
        let geometry: CameraGeometry = geometry(camera, 0.6, 10.0, 35.0, -3.0);
        let i = *geometry.model().intrinsics();
        let (width, height) = (i.width, i.height);
        let frame = render_blocks(&geometry, -2.0, -0.5, &blocks);
        let view = Image::with_layout(&frame[..], width, height, 3, width as usize * 3).unwrap();
        let config = ObstacleConfig::default();
        let mut group = c.benchmark_group(format!("obstacles_{name}"));
        group.sample_size(20);

        let pixels = (width * height) as usize;
        let (mut mask, mut temp) = (vec![0u8; pixels], vec![0u8; pixels]);
        let mut distance = vec![0u16; pixels];
        let (mut counts, mut row) = (vec![0u16; width as usize], vec![0u8; width as usize]);
        group.bench_function("green_filter", |b| {
            b.iter(|| {
                let mut out = Image::new(&mut mask[..], width, height).unwrap();
                green_mask(
                    &view,
                    &GreenThresholds::default(),
                    config.channel_order,
                    &mut out,
                )
                .unwrap();
            })
        });
        group.bench_function("opening", |b| {
            b.iter(|| {
                let mut m = Image::new(&mut mask[..], width, height).unwrap();
                let mut t = Image::new(&mut temp[..], width, height).unwrap();
                let scratch = MorphologyScratch {
                    counts: &mut counts,
                    row: &mut row,
                };
                open(&mut m, &mut t, Element::Square, 1, 255, scratch).unwrap();
            })
        });
        group.bench_function("distance_transform", |b| {
            b.iter(|| {
                let m = Image::new(&mask[..], width, height).unwrap();
                distance_transform(
                    &m,
                    &mut Image::new(&mut distance[..], width, height).unwrap(),
                )
                .unwrap();
            })
        });
        let mut runner = ObstacleRunner::new(width, height);
        group.bench_function("pipeline", |b| {
            b.iter(|| runner.detect(&view, &geometry, &config).unwrap())
        });
        // Row by row with the co-processor's layout (no lookup table, as
        // on the co-processor), beside `pipeline`: the cost of the guard
        // rows each strip recomputes.
        if name == "320x240" {
            let mut workspace = Box::new(RowsWorkspace320x240::new());
            let mut grid = Box::new(Grid320x240::new());
            let mut out = Box::new(HostObstacles::default());
            group.bench_function("pipeline_streamed", |b| {
                b.iter(|| {
                    let mut rows = ImageRows::new(&view);
                    workspace
                        .detect(&mut *grid, &mut rows, &geometry, &config, None, &mut *out)
                        .unwrap();
                })
            });
        }
        runner.use_lookup_table(&config.thresholds);
        group.bench_function("pipeline_lut", |b| {
            b.iter(|| runner.detect(&view, &geometry, &config).unwrap())
        });
        // The tools' default, the field model, in its steady state on the
        // host: the lookup table built for the estimated thresholds.
        let adaptive = ObstacleConfig::adaptive();
        let estimated = runner.detect(&view, &geometry, &adaptive).unwrap().green;
        runner.use_lookup_table(&estimated.thresholds);
        group.bench_function("pipeline_model", |b| {
            b.iter(|| runner.detect(&view, &geometry, &adaptive).unwrap())
        });
        // The colour stage alone, both ways: the lookup table of fixed
        // thresholds, and the field model (sampling, seed, regions, colours)
        // filtering in one pass with the lookup table of its seed.
        let default_lut = GreenLut::build(&config.thresholds, vec![0u32; LUT_WORDS]).unwrap();
        let seed_lut = GreenLut::build(&estimated.thresholds, vec![0u32; LUT_WORDS]).unwrap();
        group.bench_function("green_filter_lut", |b| {
            b.iter(|| {
                let mut out = Image::new(&mut mask[..], width, height).unwrap();
                green_mask_lut(&view, &default_lut, config.channel_order, &mut out).unwrap();
            })
        });
        let mut storage = Box::new(FieldModelStorage::<HOST_CELLS>::new());
        let mut grid = Box::new(HostScaleGrid::new());
        grid.compute(
            &geometry,
            width,
            height,
            MapTransform::IDENTITY,
            config.grid_config(),
        )
        .unwrap();
        let first_row = grid.first_ground_row();
        // The host's steady state: the seed's lookup table, and the field
        // lookup table (the seed's with the frame's field colours set)
        // brought up to date for each frame; and the same without the
        // field table (the seed's table on every pixel, then the field's
        // colours where a pixel is not green).
        let mut field_lut = FieldLutStorage::new(vec![0u32; LUT_WORDS]).unwrap();
        for (name, with_table) in [
            ("green_filter_model", true),
            ("green_filter_model_seed_table", false),
        ] {
            group.bench_function(name, |b| {
                b.iter(|| {
                    let mut parts = storage.parts();
                    parts.start(width, height, first_row);
                    parts.sample_frame(&view, config.channel_order);
                    parts.build(&geometry, &config.thresholds, |seed| seed);
                    let mut out = Image::new(&mut mask[..], width, height).unwrap();
                    let (seed, order) = (LutTest::of(&seed_lut).unwrap(), config.channel_order);
                    let Some(model) = parts.model() else {
                        return;
                    };
                    if with_table {
                        let mut table = field_lut.table();
                        let field = table.update(&seed_lut, model.colours()).unwrap();
                        model.filter_with_table(&view, 0, order, &seed, &field, &mut out);
                    } else {
                        model.filter(&view, 0, order, &seed, &mut out);
                    }
                })
            });
        }
        group.finish();
    }
}

criterion_group!(benches, obstacles);
criterion_main!(benches);
