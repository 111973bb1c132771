//! The whole obstacle pipeline on rendered frames with exact ground truth
//! (`tests/support/scene.rs`): every obstacle in range is found, foot points
//! land on the real footprints, and bare field markings give nothing.

use pitchvision_core::obstacle::ObstacleConfig;
use pitchvision_core::{CameraGeometry, Image};
use pitchvision_host::obstacles::{HostObstacles, ObstacleRunner};
use pitchvision_testkit::geometry;
use pitchvision_testkit::scene::{render_blocks, Block};

const CAMERA: &str = "wide_640x480.yaml";

/// Both green filters: the paper's fixed thresholds and the tools' default,
/// the field model.
fn configs() -> [(&'static str, ObstacleConfig); 2] {
    [
        ("fixed", ObstacleConfig::default()),
        ("field model", ObstacleConfig::adaptive()),
    ]
}

fn run(
    geometry: &CameraGeometry,
    robot_x: f32,
    robot_y: f32,
    blocks: &[Block],
    config: &ObstacleConfig,
) -> HostObstacles {
    let frame = render_blocks(geometry, robot_x, robot_y, blocks);
    let i = geometry.model().intrinsics();
    let image = Image::with_layout(&frame[..], i.width, i.height, 3, i.width as usize * 3).unwrap();
    let mut runner = ObstacleRunner::new(i.width, i.height);
    runner.detect(&image, geometry, config).unwrap()
}

fn robot(x: f32, y: f32, size: f32, height: f32, colour: [u8; 3]) -> Block {
    Block::square(x, y, size, height, colour)
}

#[test]
fn bare_lines_circle_and_penalty_mark_give_no_obstacle() {
    for (robot_x, robot_y, pitch) in [(-1.6, 0.2, 30.0), (1.6, -0.1, 25.0), (-0.3, 0.8, 40.0)] {
        let geometry = geometry(CAMERA, 0.55, 0.0, pitch, 2.0);
        for (mode, config) in configs() {
            let found = run(&geometry, robot_x, robot_y, &[], &config);
            assert!(
                found.points.is_empty(),
                "{mode}: robot at ({robot_x}, {robot_y}): {} points, first {:?}",
                found.points.len(),
                found.points.first()
            );
        }
    }
}

#[test]
fn robots_are_found_and_their_feet_are_where_they_stand() {
    // The median foot-point error the README states (5.2 mm at 640×480,
    // 2.3 mm at 1440×1088 with the fixed thresholds), held with a
    // millimetre or so of room. Both green filters are held to every
    // check, and to the same bound at 1440×1088 (the field model: 2.5 mm).
    // At 640×480 the field model's bound is its own (7.2 mm measured):
    // blended edge pixels of hue 77 are outside its seed's hue window
    // 56..68 and inside the fixed 35..85.
    for (camera, fixed_bound_m, model_bound_m) in
        [(CAMERA, 0.006, 0.008), ("blackfly_wide.yaml", 0.003, 0.003)]
    {
        for (mode, config) in configs() {
            let bound = if mode == "fixed" {
                fixed_bound_m
            } else {
                model_bound_m
            };
            robots_found_with(camera, bound, mode, &config);
        }
    }
}

fn robots_found_with(camera: &str, median_bound_m: f32, mode: &str, config: &ObstacleConfig) {
    let blocks = vec![
        robot(1.1, 0.15, 0.3, 0.6, [25, 25, 30]),
        robot(1.9, -0.7, 0.25, 0.5, [210, 210, 215]),
        // Standing on the halfway line.
        robot(1.6, 0.9, 0.3, 0.8, [30, 60, 200]),
    ];
    let geometry = geometry(camera, 0.55, 0.0, 30.0, 2.0);
    let found = run(&geometry, -1.6, 0.2, &blocks, config);
    assert_eq!(found.dropped_points, 0);
    let mut errors = Vec::new();
    for (index, block) in blocks.iter().enumerate() {
        let near: Vec<f32> = found
            .points
            .iter()
            .map(|p| block.distance_to_footprint(p.ground.x(), p.ground.y()))
            .filter(|d| *d < 0.3)
            .collect();
        assert!(
            near.len() >= 5,
            "block {index} found by {} points",
            near.len()
        );
    }
    let (mut on_footprint, mut in_front) = (0, 0);
    for point in &found.points {
        let (error, nearest) = blocks
            .iter()
            .map(|b| {
                (
                    b.distance_to_footprint(point.ground.x(), point.ground.y()),
                    b,
                )
            })
            .min_by(|a, b| a.0.total_cmp(&b.0))
            .unwrap();
        // Under a camera pitched down a tall body looks wider at the top, so
        // the lowest pixel of its outermost columns lies on its side and
        // projects behind it: such points are farther than the obstacle,
        // never nearer.
        let front = nearest
            .x_min
            .hypot(nearest.y_min.abs().min(nearest.y_max.abs()));
        in_front += (point.distance_m <= front - 0.1) as usize;
        on_footprint += (error <= 0.1) as usize;
        if point.distance_m <= 2.0 {
            errors.push(error);
        }
    }
    // Shadow flags against the truth: a point more than 0.1 m off every
    // footprint is behind its obstacle.
    let (mut behind, mut behind_flagged, mut on, mut on_flagged) = (0, 0, 0, 0);
    for point in &found.points {
        let error = blocks
            .iter()
            .map(|b| b.distance_to_footprint(point.ground.x(), point.ground.y()))
            .fold(f32::INFINITY, f32::min);
        if error > 0.1 {
            behind += 1;
            behind_flagged += point.shadow as u32;
        } else {
            on += 1;
            on_flagged += point.shadow as u32;
        }
    }
    println!(
        "{camera}, {mode}: shadows: {behind_flagged} of {behind} points behind a footprint, {on_flagged} of {on} on one"
    );
    // The points behind a footprint lie on the outer columns of the tall
    // boxes (the image of their vertical edges): most are flagged; of those
    // on a footprint, few are (mostly edge points a few centimetres up).
    // The box's contact shadow (S 173, V 75 on carpet of S 177, V 133) is
    // a band thinner than the field model's cells between the white box
    // and the halfway line; the model keeps it green because its rows run
    // into the field beside the box.
    assert_eq!(in_front, 0, "{camera}, {mode}: points in front of a box");
    assert!(behind_flagged as f32 >= 0.8 * behind as f32);
    assert!(on_flagged as f32 <= 0.1 * on as f32);
    // Every block is an object whose nearest point is its near face.
    for (index, block) in blocks.iter().enumerate() {
        let front = block.x_min.hypot(block.y_min.abs().min(block.y_max.abs()));
        let object = found
            .objects
            .iter()
            .find(|o| block.distance_to_footprint(o.nearest.x(), o.nearest.y()) <= 0.1)
            .unwrap_or_else(|| {
                panic!(
                    "{camera}, {mode}: block {index}: no object, {:?}",
                    found.objects
                )
            });
        assert!(
            (object.nearest_m - front).abs() <= 0.1,
            "{camera}, {mode}: block {index}: nearest {} m, front {front} m",
            object.nearest_m
        );
    }
    let share = on_footprint as f32 / found.points.len() as f32;
    assert!(
        share >= 0.85,
        "{camera}, {mode}: {share} of the points on a footprint"
    );
    errors.sort_by(f32::total_cmp);
    let median = errors[errors.len() / 2];
    println!(
        "{camera}, {mode}: median foot-point error within 2 m: {:.4} m over {} points",
        median,
        errors.len()
    );
    assert!(
        median <= median_bound_m,
        "{camera}, {mode}: median foot error {median} m, above {median_bound_m} m"
    );
    // Free space: the nearest obstacle straight ahead is the dark robot's front face.
    let ahead = found.free_space.nearest_m[HostObstacles::default().free_space.nearest_m.len() / 2];
    assert!((ahead - 0.95).abs() < 0.1, "{camera}, {mode}: {ahead}");
}

/// The shadow flag against the truth over the camera's range of pitch, 0°
/// to 60° every 5°, with the boxes ahead and off to either side (where
/// under a steep camera a vertical edge's image climbs less than a pixel a
/// column). The truth is the ray: a point more than 2 cm off every
/// footprint whose ray from the camera passes through a box more than 5 cm
/// above the ground lies on its body (an edge or a face seen from above),
/// and at least 85 % of those are flagged (the rest lie mostly at a box's
/// lower corners, where line removal rounds the cluster and the foot stops
/// short); of the points within 2 cm of a footprint (ground contacts) at
/// most 10 % are. The fixed thresholds, so that the colour
/// stage cannot move a foot; the field model's figures are printed.
#[test]
fn shadows_are_flagged_from_level_to_steep_pitch() {
    const HEIGHT_M: f32 = 0.55;
    let camera = glam::Vec3::new(0.0, 0.0, HEIGHT_M);
    for pitch in (0..=60).step_by(5) {
        let pitch = pitch as f32;
        // Where the optical axis meets the ground, within the boxes' reach.
        let ahead_m = if pitch < 15.0 {
            2.0
        } else {
            (HEIGHT_M / pitch.to_radians().tan()).clamp(0.6, 2.0) + 0.2
        };
        for side in [-0.5f32, 0.0, 0.5] {
            let blocks = [
                robot(ahead_m, 0.15 + side * ahead_m, 0.3, 0.6, [25, 25, 30]),
                robot(
                    ahead_m + 0.2,
                    -0.45 + side * ahead_m,
                    0.25,
                    0.5,
                    [210, 210, 215],
                ),
            ];
            let geometry = geometry(CAMERA, HEIGHT_M, 0.0, pitch, 2.0);
            for (mode, config) in configs() {
                let found = run(&geometry, -1.6, 0.2, &blocks, &config);
                let (mut body, mut body_flagged, mut contact, mut contact_flagged) = (0, 0, 0, 0);
                for point in &found.points {
                    let (x, y) = (point.ground.x(), point.ground.y());
                    let error = blocks
                        .iter()
                        .map(|b| b.distance_to_footprint(x, y))
                        .fold(f32::INFINITY, f32::min);
                    if error > 0.02 && blocks.iter().any(|b| b.hides(camera, x, y, 0.05)) {
                        body += 1;
                        body_flagged += point.shadow as u32;
                    } else if error <= 0.02 {
                        contact += 1;
                        contact_flagged += point.shadow as u32;
                    }
                }
                let case = format!("pitch {pitch}°, side {side}, {mode}");
                println!(
                    "{case}: {body_flagged} of {body} on a body flagged, \
                     {contact_flagged} of {contact} contacts"
                );
                if mode == "fixed" {
                    assert!(contact >= 20, "{case}: {contact} contact points");
                    assert!(
                        body_flagged as f32 >= 0.85 * body as f32,
                        "{case}: {body_flagged} of {body} points on a body flagged"
                    );
                    assert!(
                        contact_flagged as f32 <= 0.1 * contact as f32,
                        "{case}: {contact_flagged} of {contact} contact points flagged"
                    );
                }
            }
        }
    }
}

/// A white box standing just inside the centre circle, its front face on
/// the line's inner edge, so that the arc runs along its foot in the image:
/// the foot walk reaches the line's near edge, 5 cm in front of the box
/// (a median foot error of 4.6 cm without the lift), unless the line is
/// recognised beside the box and the foot is lifted to its far edge. At 30°
/// and 45° pitch, 640×480 and 1440×1088, with the box straight ahead (the
/// arc across the view) and 15° round the circle (the arc at a slant under
/// the box's face), the median distance of the foot points (not flagged as
/// shadows, within 0.3 m) to the footprint's boundary is held to 2 cm in
/// both green modes (measured: 0.3 to 1.4 cm fixed, 0.3 to 1.5 cm with the
/// field model; the arc curves away from the flat face). The nearest
/// point, which may come from a column at the box's edge whose walk ends on
/// its limit inside the line, is printed.
#[test]
fn a_robot_touching_a_line_has_its_feet_on_its_footprint() {
    const LINE_INNER_EDGE_M: f32 = 0.75 - 0.025;
    const SIZE_M: f32 = 0.25;
    let (robot_x, robot_y) = (-2.0f32, 0.0f32);
    for camera in [CAMERA, "blackfly_wide.yaml"] {
        for pitch in [30.0f32, 45.0] {
            let geometry = geometry(camera, 0.55, 0.0, pitch, 0.0);
            for round_deg in [180.0f32, 165.0] {
                let angle = round_deg.to_radians();
                let centre_m = LINE_INNER_EDGE_M - SIZE_M / 2.0;
                let block = Block::square(
                    centre_m * angle.cos() - robot_x,
                    centre_m * angle.sin() - robot_y,
                    SIZE_M,
                    0.5,
                    [220, 220, 225],
                );
                for (mode, config) in configs() {
                    let found = run(&geometry, robot_x, robot_y, &[block], &config);
                    let mut errors: Vec<f32> = found
                        .points
                        .iter()
                        .filter(|p| !p.shadow)
                        .map(|p| block.distance_to_footprint(p.ground.x(), p.ground.y()))
                        .filter(|e| *e < 0.3)
                        .collect();
                    assert!(errors.len() >= 20, "{} points", errors.len());
                    errors.sort_by(f32::total_cmp);
                    let median = errors[errors.len() / 2];
                    let front = block.x_min.hypot(block.y_min.abs().min(block.y_max.abs()));
                    let nearest = found
                        .points
                        .iter()
                        .map(|p| p.distance_m)
                        .fold(f32::INFINITY, f32::min);
                    let case = format!("{camera}, pitch {pitch}°, {round_deg}° round, {mode}");
                    println!(
                        "{case}: median foot error {median:.3} m over {} points; nearest {nearest:.3} m, front {front:.3} m",
                        errors.len()
                    );
                    assert!(median <= 0.02, "{case}: median foot error {median} m");
                }
            }
        }
    }
}
