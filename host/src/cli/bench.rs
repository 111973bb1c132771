//! `bench`: the obstacle pipeline or a detector timed per stage on one
//! frame (medians).

use std::io::Write;
use std::path::{Path, PathBuf};
use std::time::Instant;

use clap::Args;
use pitchvision_core::obstacle::Stage;
use pitchvision_core::ChannelOrder;

use super::load_geometry;
use super::obstacles::{load_frame, FrameArgs, LoadedFrame};
use crate::detector::{Detector, DetectorConfig};
use crate::image_file::{load_rgb, RgbImage};
use crate::obstacles::ObstacleRunner;

#[derive(Debug, Args)]
pub(super) struct BenchArgs {
    #[command(flatten)]
    input: FrameArgs,
    /// Frames to time.
    #[arg(long, default_value_t = 50)]
    iterations: u32,
    /// Print JSON instead of a table.
    #[arg(long)]
    json: bool,
    /// Classify green with the HSV conversion instead of the lookup table.
    #[arg(long)]
    no_lut: bool,
    /// Threads of the obstacle detector's pixel stages (strips of rows;
    /// the same result on any number).
    #[arg(long, default_value_t = 1)]
    threads: usize,
    /// Time this ONNX detector (per stage) instead of the obstacle pipeline.
    #[arg(long)]
    model: Option<PathBuf>,
}

pub(super) fn bench(args: &BenchArgs, out: &mut dyn Write) -> anyhow::Result<()> {
    anyhow::ensure!(args.iterations >= 1, "--iterations must be at least 1");
    if let Some(model) = &args.model {
        return bench_detector(args, model, out);
    }
    let LoadedFrame {
        frame,
        geometry,
        config,
    } = load_frame(&args.input)?;
    let view = frame.view();
    anyhow::ensure!(args.threads >= 1, "--threads must be at least 1");
    let mut runner = ObstacleRunner::new(frame.width(), frame.height());
    if !args.no_lut {
        runner.use_tables(&config);
    }
    runner.set_threads(args.threads);
    const STAGES: usize = Stage::ALL.len();
    let mut samples: Vec<[f64; STAGES + 1]> = Vec::with_capacity(args.iterations as usize);
    // One untimed frame warms the caches and the buffers.
    runner.detect(&view, &geometry, &config)?;
    for _ in 0..args.iterations {
        let start = Instant::now();
        let mut last = start;
        let mut times = [0.0f64; STAGES + 1];
        runner.detect_observed(&view, &geometry, &config, |stage| {
            let now = Instant::now();
            // A stage reported twice (a frame run again whole) adds up.
            if let Some(k) = Stage::ALL.iter().position(|s| *s == stage) {
                times[k] += (now - last).as_secs_f64() * 1e3;
            }
            last = now;
        })?;
        times[STAGES] = start.elapsed().as_secs_f64() * 1e3;
        samples.push(times);
    }
    let median = |k: usize| {
        let mut values: Vec<f64> = samples.iter().map(|s| s[k]).collect();
        values.sort_by(f64::total_cmp);
        values[values.len() / 2]
    };
    let mut rows: Vec<(&str, f64)> = Stage::ALL
        .iter()
        .enumerate()
        .map(|(k, s)| (s.name(), median(k)))
        .collect();
    rows.push(("total", median(STAGES)));
    write_bench_rows(
        args,
        &frame,
        &rows,
        "obstacle pipeline (single thread)",
        out,
    )
}

pub(super) fn bench_detector(
    args: &BenchArgs,
    model: &Path,
    out: &mut dyn Write,
) -> anyhow::Result<()> {
    let geometry = load_geometry(&args.input.camera, &args.input.pose)?;
    let frame = load_rgb(&args.input.frame)?;
    let view = frame.view();
    let mut detector = Detector::load(model, DetectorConfig::default())?;
    detector.detect(&view, ChannelOrder::Rgb, &geometry)?;
    let mut samples: Vec<[f64; 6]> = Vec::new();
    for _ in 0..args.iterations {
        let start = Instant::now();
        let (_, t) = detector.detect(&view, ChannelOrder::Rgb, &geometry)?;
        let total = start.elapsed().as_secs_f64() * 1e3;
        samples.push([
            t.preprocess_ms,
            t.s_channel_ms,
            t.inference_ms,
            t.decode_ms,
            t.nms_ms,
            total,
        ]);
    }
    let names = [
        "preprocess",
        "s_channel",
        "inference",
        "decode",
        "nms",
        "total",
    ];
    let rows: Vec<(&str, f64)> = names
        .iter()
        .enumerate()
        .map(|(k, name)| {
            let mut values: Vec<f64> = samples.iter().map(|s| s[k]).collect();
            values.sort_by(f64::total_cmp);
            (*name, values[values.len() / 2])
        })
        .collect();
    write_bench_rows(
        args,
        &frame,
        &rows,
        &format!("model {}", model.display()),
        out,
    )
}

pub(super) fn write_bench_rows(
    args: &BenchArgs,
    frame: &RgbImage,
    rows: &[(&str, f64)],
    what: &str,
    out: &mut dyn Write,
) -> anyhow::Result<()> {
    if args.json {
        let map: serde_json::Map<String, serde_json::Value> = rows
            .iter()
            .map(|(name, ms)| (format!("{name}_ms"), serde_json::json!(ms)))
            .collect();
        writeln!(out, "{}", serde_json::Value::Object(map))?;
    } else {
        writeln!(
            out,
            "{}×{}, {what}, {} iterations, median per stage:",
            frame.width(),
            frame.height(),
            args.iterations
        )?;
        for (name, ms) in rows {
            writeln!(out, "  {name:20} {ms:9.3} ms")?;
        }
    }
    Ok(())
}
