//! Renders the obstacle-detector fixture frames into `fixtures/frames/` with
//! the test kit's ray caster (`tests/support/scene.rs`), each with its
//! `POSE.json` sidecar and a ground-truth JSON of its obstacles. Run on
//! purpose and read the diff: `cargo run --release --example make_fixture_frames`.
//! The renderer issue replaces these with `pitchvision synth` frames.

use std::path::Path;

use pitchvision_core::CameraGeometry;
use pitchvision_host::frame_file::save_rgb;
use pitchvision_testkit::scene::{field_markings, Block, Scene};
use pitchvision_testkit::{camera, fixture, pose_deg};

struct Frame {
    name: &'static str,
    camera: &'static str,
    pose: (f32, f32, f32, f32),
    robot_at: (f32, f32),
    blocks: Vec<Block>,
}

fn block(x: f32, y: f32, size: f32, height: f32, colour: [u8; 3]) -> Block {
    Block {
        x_min: x - size / 2.0,
        x_max: x + size / 2.0,
        y_min: y - size / 2.0,
        y_max: y + size / 2.0,
        height,
        colour,
    }
}

fn main() -> anyhow::Result<()> {
    let frames = [
        Frame {
            name: "lines_only_640x480",
            camera: "wide_640x480.yaml",
            pose: (0.55, 0.0, 30.0, 2.0),
            robot_at: (-1.6, 0.2),
            blocks: vec![],
        },
        Frame {
            name: "robots_640x480",
            camera: "wide_640x480.yaml",
            pose: (0.55, 0.0, 30.0, 2.0),
            robot_at: (-1.6, 0.2),
            blocks: vec![
                block(1.1, 0.15, 0.3, 0.6, [25, 25, 30]),
                block(1.9, -0.7, 0.25, 0.5, [210, 210, 215]),
                block(1.6, 0.9, 0.3, 0.8, [30, 60, 200]),
            ],
        },
        Frame {
            name: "robots_1440x1088",
            camera: "blackfly_wide.yaml",
            pose: (0.6, 10.0, 35.0, -3.0),
            robot_at: (-2.0, -0.5),
            blocks: vec![
                block(0.9, 0.2, 0.3, 0.7, [20, 20, 25]),
                block(1.7, 0.9, 0.35, 0.9, [220, 220, 225]),
                block(2.3, -0.4, 0.12, 0.12, [235, 235, 235]),
            ],
        },
    ];
    let dir = fixture("frames");
    std::fs::create_dir_all(&dir)?;
    for frame in frames {
        let (h, yaw, pitch, roll) = frame.pose;
        let geometry = CameraGeometry::new(camera(frame.camera), pose_deg(h, yaw, pitch, roll));
        let scene = Scene {
            markings: field_markings(frame.robot_at.0, frame.robot_at.1),
            blocks: frame.blocks.clone(),
        };
        let i = geometry.model().intrinsics();
        save_rgb(
            &dir.join(format!("{}.png", frame.name)),
            i.width,
            i.height,
            scene.render(&geometry),
        )?;
        let pose = serde_json::json!({"height_m": h, "pitch_deg": pitch, "roll_deg": roll, "yaw_deg": yaw});
        write(&dir.join(format!("{}.pose.json", frame.name)), &pose)?;
        let truth: Vec<_> = frame
            .blocks
            .iter()
            .map(|b| serde_json::json!({"x_min": b.x_min, "x_max": b.x_max, "y_min": b.y_min, "y_max": b.y_max, "height_m": b.height}))
            .collect();
        let truth = serde_json::json!({"camera": frame.camera, "robot_on_field": [frame.robot_at.0, frame.robot_at.1], "obstacles": truth});
        write(&dir.join(format!("{}.truth.json", frame.name)), &truth)?;
        println!("{}", frame.name);
    }
    Ok(())
}

fn write(path: &Path, value: &serde_json::Value) -> anyhow::Result<()> {
    std::fs::write(path, serde_json::to_string_pretty(value)? + "\n")?;
    Ok(())
}
