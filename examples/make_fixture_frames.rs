//! Renders the fixture frames of `fixtures/frames/` with `pitchvision synth`'s
//! renderer: hand-placed scenes for the cases the tests must cover, at
//! 1440×1088 (the Blackfly) and 640×480 (one also at 320×240, the
//! co-processor's frame), each with its sidecar (camera, pose,
//! objects, footprints), per-pixel labels and YOLO labels. Run on purpose and
//! read the diff: `cargo run --release --example make_fixture_frames`, then
//! `REGENERATE=1 cargo test --test it obstacles_cli::` for the golden outputs.

use pitchvision_core::CameraGeometry;
use pitchvision_host::synth::render::RenderSetup;
use pitchvision_host::synth::rng::Rng;
use pitchvision_host::synth::scene::{
    ball, field_markings, goals, referee, rgb, robot, Look, Object, Scene,
};
use pitchvision_host::synth::{render_scene, write_flat};
use pitchvision_testkit::{camera, fixture, pose_deg};

struct Scenario {
    name: &'static str,
    /// Camera height, yaw, pitch, roll (degrees).
    pose: (f32, f32, f32, f32),
    /// The robot on the field: x, y, heading (degrees).
    robot: (f32, f32, f32),
    objects: fn(&mut Rng) -> Vec<Object>,
    look: fn() -> Look,
    /// Also at 1440×1088 (all are at 640×480).
    full_size: bool,
}

/// Scenarios also rendered at 320×240: the co-processor firmware's frame
/// in flash.
const CO_PROCESSOR: &[&str] = &["robots_near"];

const BLACK: [u8; 3] = [25, 25, 30];
const WHITE: [u8; 3] = [220, 220, 225];

fn nothing(_: &mut Rng) -> Vec<Object> {
    vec![]
}

fn c(v: [u8; 3]) -> [f32; 3] {
    rgb(v[0], v[1], v[2])
}

fn scenarios() -> Vec<Scenario> {
    vec![
        Scenario {
            name: "lines_only",
            pose: (0.55, 0.0, 30.0, 2.0),
            robot: (-1.6, 0.2, 0.0),
            objects: nothing,
            look: Look::plain,
            full_size: true,
        },
        Scenario {
            name: "centre_circle_close",
            pose: (0.5, 0.0, 55.0, 0.0),
            robot: (-1.2, 0.1, 0.0),
            objects: nothing,
            look: Look::plain,
            full_size: true,
        },
        Scenario {
            name: "penalty_mark",
            pose: (0.55, 0.0, 40.0, 0.0),
            robot: (2.0, 0.1, 0.0),
            objects: nothing,
            look: Look::plain,
            full_size: false,
        },
        Scenario {
            name: "ball_near",
            pose: (0.55, 0.0, 45.0, 0.0),
            robot: (1.0, -0.5, 0.0),
            objects: |_| vec![ball(1.6, -0.45)],
            look: Look::plain,
            full_size: true,
        },
        Scenario {
            name: "ball_far",
            pose: (0.6, 0.0, 8.0, 0.0),
            robot: (-3.0, 1.0, 0.0),
            objects: |_| vec![ball(2.0, 0.8)],
            look: Look::plain,
            full_size: false,
        },
        Scenario {
            name: "robots_near",
            pose: (0.55, 0.0, 30.0, 0.0),
            robot: (-1.0, 0.0, 0.0),
            objects: |rng| {
                vec![
                    robot(rng, (0.0, 0.2, 3.0), 0.6, (c(BLACK), rgb(200, 30, 30)), 0),
                    robot(rng, (0.4, -0.5, 1.0), 0.8, (c(WHITE), rgb(30, 60, 200)), 1),
                ]
            },
            look: Look::plain,
            full_size: true,
        },
        Scenario {
            name: "robots_far",
            pose: (0.6, 0.0, 10.0, 0.0),
            robot: (-2.5, 0.0, 0.0),
            objects: |rng| {
                vec![
                    robot(rng, (2.0, 0.5, 2.0), 0.7, (c(BLACK), c(BLACK)), 0),
                    robot(
                        rng,
                        (2.4, -1.0, -1.0),
                        0.9,
                        (c(WHITE), rgb(240, 140, 20)),
                        1,
                    ),
                ]
            },
            look: Look::plain,
            full_size: false,
        },
        Scenario {
            name: "robot_occluded",
            pose: (0.55, 0.0, 25.0, 0.0),
            robot: (-1.0, 0.3, 0.0),
            objects: |rng| {
                vec![
                    robot(rng, (0.2, 0.3, 0.0), 0.5, (c(BLACK), c(BLACK)), 0),
                    robot(rng, (1.0, 0.6, 1.5), 0.9, (c(WHITE), rgb(130, 30, 160)), 0),
                ]
            },
            look: Look::plain,
            full_size: true,
        },
        Scenario {
            name: "goal_posts",
            pose: (0.6, 0.0, 12.0, 0.0),
            robot: (2.2, 0.3, 0.0),
            objects: |_| vec![ball(3.4, -0.2)],
            look: Look::plain,
            full_size: true,
        },
        Scenario {
            name: "referee",
            pose: (0.55, 0.0, 20.0, 0.0),
            robot: (0.0, -1.0, 0.0),
            objects: |rng| vec![referee(rng, 1.8, -0.6, 2.5, 1.75, rgb(20, 20, 20))],
            look: Look::plain,
            full_size: false,
        },
        Scenario {
            name: "pitched_up",
            pose: (0.6, 0.0, -20.0, 0.0),
            robot: (0.0, 0.0, 0.0),
            objects: nothing,
            look: Look::plain,
            full_size: false,
        },
        Scenario {
            name: "strong_roll",
            pose: (0.55, 0.0, 35.0, 20.0),
            robot: (-1.0, 0.5, 0.0),
            objects: |rng| {
                vec![
                    robot(rng, (0.3, 0.5, 0.5), 0.6, (c(BLACK), rgb(200, 30, 30)), 0),
                    ball(0.0, 0.0),
                ]
            },
            look: Look::plain,
            full_size: false,
        },
        Scenario {
            name: "bad_lighting",
            pose: (0.55, 0.0, 30.0, 0.0),
            robot: (-1.0, 0.0, 0.0),
            objects: |rng| {
                vec![
                    robot(rng, (0.0, 0.2, 3.0), 0.6, (c(BLACK), rgb(200, 30, 30)), 0),
                    ball(-0.2, -0.4),
                ]
            },
            look: || Look {
                exposure: 0.45,
                white_balance: [1.2, 1.0, 0.8],
                noise_sigma: 5.0,
                vignetting: 0.35,
                ..Look::plain()
            },
            full_size: false,
        },
    ]
}

fn main() -> anyhow::Result<()> {
    let dir = fixture("frames");
    std::fs::create_dir_all(&dir)?;
    for (suffix, camera_file) in [
        ("640x480", "wide_640x480.yaml"),
        ("1440x1088", "blackfly_wide.yaml"),
        ("320x240", "wide_320x240.yaml"),
    ] {
        let model = camera(camera_file);
        let setup = RenderSetup::new(
            &CameraGeometry::new(model, pose_deg(0.5, 0.0, 30.0, 0.0)),
            2,
            &field_markings(),
        );
        for scenario in scenarios() {
            if suffix == "1440x1088" && !scenario.full_size {
                continue;
            }
            if suffix == "320x240" && !CO_PROCESSOR.contains(&scenario.name) {
                continue;
            }
            let mut rng = Rng::new(2026);
            let mut objects = goals();
            objects.extend((scenario.objects)(&mut rng));
            let scene = Scene {
                markings: field_markings(),
                objects,
                look: (scenario.look)(),
            };
            let (h, yaw, pitch, roll) = scenario.pose;
            let geometry = CameraGeometry::new(model, pose_deg(h, yaw, pitch, roll));
            let (x, y, heading) = scenario.robot;
            let name = format!("{}_{suffix}", scenario.name);
            let frame = render_scene(
                &name,
                geometry,
                (x, y, heading.to_radians()),
                scene,
                &setup,
                2,
            );
            write_flat(&dir, &frame)?;
            println!("{name}");
        }
    }
    Ok(())
}
