//! `eval`: a detector scored on a labelled dataset, or a results file
//! scored again.

use std::io::Write;
use std::path::PathBuf;

use anyhow::Context;
use clap::Args;

use super::ensure_containment;

#[derive(Debug, Args)]
pub(super) struct EvalArgs {
    /// The ONNX model to run over the split.
    #[arg(long, required_unless_present = "predictions")]
    model: Option<PathBuf>,
    /// Score these COCO-format results instead of running a model.
    #[arg(long, conflicts_with = "model")]
    predictions: Option<PathBuf>,
    /// Dataset directory with coco_SPLIT.json, images/ and meta/ (or the
    /// frames with their sidecars beside them, and --coco).
    #[arg(long)]
    dataset: PathBuf,
    /// Ground truth in COCO form, `file_name` relative to --dataset (default:
    /// DIR/coco_SPLIT.json). Frames without a pose evaluate RGB models only.
    #[arg(long)]
    coco: Option<PathBuf>,
    /// Split to score.
    #[arg(long, default_value = "test")]
    split: String,
    /// Lowest score kept (darknet's map uses 0.005).
    #[arg(long, default_value_t = 0.005)]
    confidence: f32,
    /// NMS: drop a box when more than this share of it lies inside a
    /// stronger box of its class. Off (1) by default, as in darknet's map;
    /// 0.8 scores the NMS of `detect` and `run`.
    #[arg(long, default_value_t = 1.0)]
    containment: f32,
    #[command(flatten)]
    pose_error: crate::pose_error::PoseErrorArgs,
    /// Write the detections in COCO results format.
    #[arg(long)]
    predictions_out: Option<PathBuf>,
    /// Write precision–recall curves (pr_iou50.png … pr_iou90.png) here.
    #[arg(long)]
    plots: Option<PathBuf>,
    /// ONNX Runtime threads (default: the machine's cores).
    #[arg(long)]
    threads: Option<usize>,
    /// Print one JSON object instead of the table.
    #[arg(long)]
    json: bool,
}

pub(super) fn run_eval(args: &EvalArgs, out: &mut dyn Write) -> anyhow::Result<()> {
    use crate::eval::plot::{write_pr_curves, ClassCurve};
    use crate::eval::{
        load_ground_truth, metrics, predict, score_classes, CocoResult, EvalOptions,
    };
    ensure_containment(args.containment)?;

    let pose_error = args.pose_error.pose_error();
    pose_error.check()?;
    anyhow::ensure!(
        pose_error.is_none() || args.model.is_some(),
        "pose errors change the detector's input: give --model, not --predictions"
    );
    let (dataset, results, classes) = match (&args.model, &args.predictions) {
        (Some(model), _) => {
            let (dataset, results, classes) = predict(&EvalOptions {
                model: model.clone(),
                dataset: args.dataset.clone(),
                ground_truth: args.coco.clone(),
                split: args.split.clone(),
                confidence: args.confidence,
                containment: args.containment,
                threads: args.threads,
                pose_error,
                progress: std::io::IsTerminal::is_terminal(&std::io::stderr()),
            })?;
            (dataset, results, Some(classes))
        }
        (None, Some(path)) => {
            let dataset = load_ground_truth(&args.dataset, &args.split, args.coco.as_deref())?;
            let text = std::fs::read_to_string(path)
                .with_context(|| format!("cannot read {}", path.display()))?;
            let results: Vec<CocoResult> = serde_json::from_str(&text)
                .with_context(|| format!("{}: not a COCO results file", path.display()))?;
            (dataset, results, None)
        }
        (None, None) => anyhow::bail!("give --model or --predictions"),
    };
    if let Some(path) = &args.predictions_out {
        std::fs::write(path, serde_json::to_string(&results)? + "\n")
            .with_context(|| format!("cannot write {}", path.display()))?;
    }
    let report = score_classes(&dataset, &results, classes.as_deref())?;
    if let Some(dir) = &args.plots {
        std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
        let (truths, predictions) = crate::eval::to_boxes(&dataset, &results)?;
        for threshold in crate::eval::PAPER_THRESHOLDS {
            let curves: Vec<metrics::Curve> = (0..dataset.categories.len())
                .map(|c| metrics::darknet_curve(&truths, &predictions, c, threshold))
                .collect();
            let classes: Vec<ClassCurve> = dataset
                .categories
                .iter()
                .zip(&curves)
                .map(|(category, curve)| ClassCurve {
                    name: &category.name,
                    curve,
                })
                .collect();
            let path = dir.join(format!("pr_iou{:.0}.png", threshold * 100.0));
            write_pr_curves(&classes, threshold, &path)?;
        }
    }
    if args.json {
        writeln!(out, "{}", serde_json::to_string_pretty(&report)?)?;
        return Ok(());
    }
    writeln!(
        out,
        "{} images, {} boxes, {} detections (score ≥ {})",
        report.images, report.truths, report.detections, args.confidence
    )?;
    writeln!(out, "darknet all-point AP:")?;
    for at in &report.darknet {
        let classes: Vec<String> = at
            .per_class
            .iter()
            .map(|(name, ap)| format!("{name} {ap:.3}"))
            .collect();
        writeln!(
            out,
            "  IoU {:.1}: mAP {:.3}  ({})",
            at.iou,
            at.map,
            classes.join(", ")
        )?;
    }
    writeln!(out, "COCO mAP@[.5:.95] {:.3}", report.coco_map_50_95)?;
    let unmatched = &report.unmatched;
    writeln!(
        out,
        "at score ≥ {}: {} detections, {} overlapping no labelled object ({:.2} a frame)",
        unmatched.confidence,
        unmatched.detections,
        unmatched.overlapping_nothing,
        unmatched.per_frame
    )?;
    let found: Vec<String> = report
        .found
        .iter()
        .map(|f| format!("{} {} of {}", f.class, f.found, f.truths))
        .collect();
    writeln!(
        out,
        "at score ≥ {}, found at IoU ≥ 0.5: {}",
        unmatched.confidence,
        found.join(", ")
    )?;
    Ok(())
}
