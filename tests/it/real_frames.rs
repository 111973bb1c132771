//! The green filter on real robot frames (`fixtures/real/`), fixed
//! thresholds against the field model (`[green] mode = "auto"`, the
//! default), scored on hand-made pixel masks.
//!
//! - *Field recall*: the share of the mask's field pixels the green filter
//!   calls green.
//! - *Obstacle rejection*: the share of its ball, robot and goal pixels it
//!   calls not green. Line pixels may go either way (the distance transform
//!   removes lines whether they are green or not); uncertain and other
//!   pixels are ignored.
//!
//! The frames carry no pose. Each runs through the whole detector with a
//! NAO-like camera (0.5 m high, f = 560 px at 640×480, no distortion) and a
//! pitch stated here, chosen so that the horizon lies about 40 rows above
//! the highest field pixel. The pose decides where the model starts
//! sampling and how wide and deep its regions are on the ground. The green
//! mask is then the filter over the whole frame as the detector made it
//! (the `green.png` of `--dump-stages`).
//!
//! The field model's constants were set on the *design* half of the frames
//! ([`DESIGN`]) and checked once on the other half; both are reported.
//!
//! `cargo test --test it real_frames:: -- --nocapture` prints the table.

use pitchvision_core::obstacle::stages::colour::GREEN;
use pitchvision_core::obstacle::stages::field_colour::GreenSource;
use pitchvision_core::obstacle::stages::field_model::green_mask_with_model;
use pitchvision_core::obstacle::{GreenMode, ObstacleConfig};
use pitchvision_core::{
    CameraGeometry, CameraModel, CameraPose, ChannelOrder, Distortion, Image, Intrinsics,
};
use pitchvision_host::image_file::{load_rgb, RgbImage};
use pitchvision_host::obstacles::ObstacleRunner;
use pitchvision_testkit::fixture;

/// HULKs' segmentation frames and the pitch each is run with, degrees.
const HULKS: [(&str, f32); 8] = [
    ("00096", 6.0),
    ("00104", 21.0),
    ("00123", 24.0),
    ("00136", 21.0),
    ("00148", 26.0),
    ("00159", 1.0),
    ("00165", 27.0),
    ("00211", 5.0),
];

/// The frames the field model was designed on; the rest were held out.
const DESIGN: [&str; 5] = ["00096", "00123", "00159", "00165", "segmentation_1_1"];

/// TORSO-21's two humanoid frames (image, mask) and their pitch.
const TORSO21: [(&str, &str, f32); 2] = [
    ("segmentation_1_1", "segmentation_1_0", 26.0),
    ("segmentation_2_1", "segmentation_2_0", 22.0),
];

/// Mask classes of the HULKs frames (RGB).
const FIELD: [u8; 3] = [245, 41, 5];
const OBSTACLES: [[u8; 3]; 3] = [[199, 92, 10], [10, 193, 199], [199, 10, 193]];

fn geometry(width: u32, height: u32, pitch_deg: f32) -> CameraGeometry {
    let f = 560.0 * width as f32 / 640.0;
    let intrinsics = Intrinsics {
        fx: f,
        fy: f,
        cx: (width as f32 - 1.0) / 2.0,
        cy: (height as f32 - 1.0) / 2.0,
        width,
        height,
    };
    let camera = CameraModel::new(intrinsics, Distortion::None).unwrap();
    let pose = CameraPose::from_height_and_angles(0.5, 0.0, pitch_deg.to_radians(), 0.0).unwrap();
    CameraGeometry::new(camera, pose)
}

/// The green mask the detector's green filter gives on the whole frame,
/// and whether its thresholds were estimated.
fn green(frame: &RgbImage, pitch_deg: f32, mode: GreenMode) -> (Vec<bool>, bool) {
    let (width, height) = (frame.width(), frame.height());
    let config = ObstacleConfig {
        green_mode: mode,
        ..ObstacleConfig::default()
    };
    let mut runner = ObstacleRunner::new(width, height);
    let found = runner
        .detect(&frame.view(), &geometry(width, height, pitch_deg), &config)
        .unwrap();
    assert_eq!(found.field_model.is_some(), mode == GreenMode::Auto);
    let mut mask = vec![0u8; (width * height) as usize];
    green_mask_with_model(
        &frame.view(),
        &found.green.thresholds,
        runner
            .field_model()
            .filter(|_| found.field_model.is_some())
            .as_ref(),
        ChannelOrder::Rgb,
        &mut Image::new(&mut mask[..], width, height).unwrap(),
    )
    .unwrap();
    let estimated = matches!(found.green.source, GreenSource::Estimated { .. });
    (mask.iter().map(|&m| m == GREEN).collect(), estimated)
}

/// Share of `wanted` pixels where the mask says `value`.
fn share(mask: &[bool], wanted: impl Fn(usize) -> bool, value: bool) -> Option<f64> {
    let (hits, total) = (0..mask.len())
        .filter(|&i| wanted(i))
        .fold((0usize, 0usize), |(hits, total), i| {
            (hits + (mask[i] == value) as usize, total + 1)
        });
    (total > 0).then(|| hits as f64 / total as f64)
}

struct Score {
    recall: f64,
    rejection: Option<f64>,
    estimated: bool,
}

fn score_hulks(name: &str, pitch_deg: f32, mode: GreenMode) -> Score {
    let frame = load_rgb(&fixture(&format!("real/hulks/images/{name}.png"))).unwrap();
    let labels = load_rgb(&fixture(&format!("real/hulks/masks/{name}.png"))).unwrap();
    let class = |i: usize| -> [u8; 3] {
        let p = &labels.as_slice()[3 * i..3 * i + 3];
        [p[0], p[1], p[2]]
    };
    let (mask, estimated) = green(&frame, pitch_deg, mode);
    Score {
        recall: share(&mask, |i| class(i) == FIELD, true).expect("field pixels"),
        rejection: share(&mask, |i| OBSTACLES.contains(&class(i)), false),
        estimated,
    }
}

fn score_torso21(image: &str, labels: &str, pitch_deg: f32, mode: GreenMode) -> Score {
    let frame = load_rgb(&fixture(&format!("real/torso21/{image}.png"))).unwrap();
    let labels = load_rgb(&fixture(&format!("real/torso21/{labels}.png"))).unwrap();
    let (mask, estimated) = green(&frame, pitch_deg, mode);
    Score {
        recall: share(&mask, |i| labels.as_slice()[3 * i] == 254, true).expect("field pixels"),
        rejection: None,
        estimated,
    }
}

fn cell(value: Option<f64>) -> String {
    value.map_or("—".into(), |v| format!("{v:.3}"))
}

#[test]
fn the_field_model_on_real_frames() {
    println!("| frame | half | fixed recall | fixed rejection | auto recall | auto rejection |");
    println!("|---|---|---|---|---|---|");
    let (mut recalls, mut rejections) = (Vec::new(), Vec::new());
    let mut row = |name: &str, label: String, fixed: Score, auto: Score| {
        let half = if DESIGN.contains(&name) {
            "design"
        } else {
            "held out"
        };
        println!(
            "| {label} | {half} | {:.3} | {} | {:.3} | {} |",
            fixed.recall,
            cell(fixed.rejection),
            auto.recall,
            cell(auto.rejection)
        );
        assert!(auto.estimated, "{name}: the estimate fell back");
        // The goals of every masked frame.
        assert!(auto.recall >= 0.90, "{name}: recall {:.3}", auto.recall);
        if let Some(rejection) = auto.rejection {
            assert!(rejection >= 0.80, "{name}: rejection {rejection:.3}");
            rejections.push(rejection);
        }
        recalls.push(auto.recall);
    };
    for (name, pitch) in HULKS {
        let fixed = score_hulks(name, pitch, GreenMode::Fixed);
        let auto = score_hulks(name, pitch, GreenMode::Auto);
        row(name, format!("HULKs {name}"), fixed, auto);
    }
    for (image, labels, pitch) in TORSO21 {
        let fixed = score_torso21(image, labels, pitch, GreenMode::Fixed);
        let auto = score_torso21(image, labels, pitch, GreenMode::Auto);
        row(image, format!("TORSO-21 {image}"), fixed, auto);
    }
    let mean = |values: &[f64]| values.iter().sum::<f64>() / values.len() as f64;
    println!(
        "| mean | all | | | {:.3} | {:.3} |",
        mean(&recalls),
        mean(&rejections)
    );
    assert!(mean(&recalls) >= 0.96, "mean recall {:.3}", mean(&recalls));
    assert!(
        mean(&rejections) >= 0.92,
        "mean rejection {:.3}",
        mean(&rejections)
    );
}
