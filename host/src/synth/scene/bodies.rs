//! The bodies on the field: the ball, humanoid robots of several builds and
//! the referee, built from capsules and boxes.

use glam::{Mat3, Vec3};

use super::super::rng::Rng;
use super::super::shapes::Shape;
use super::look::colour;
use super::*;

pub(super) fn capsule(a: Vec3, b: Vec3, radius: f32, material: Material) -> Part {
    Part {
        shape: Shape::Capsule { a, b, radius },
        material,
    }
}

pub(super) fn cuboid(centre: Vec3, axes: Mat3, half: Vec3, material: Material) -> Part {
    Part {
        shape: Shape::Cuboid { centre, axes, half },
        material,
    }
}

/// Where and what a humanoid is.
pub(super) struct Humanoid {
    /// Field position of its feet.
    pub(super) x: f32,
    pub(super) y: f32,
    /// Facing, radians.
    pub(super) heading: f32,
    /// Standing height, metres.
    pub(super) height: f32,
    /// Limb and head colour.
    pub(super) body: [f32; 3],
    /// Torso colour.
    pub(super) jersey: [f32; 3],
    /// 0 standing, 1 walking, 2 fallen.
    pub(super) state: u32,
}

/// The parts of a humanoid (proportions drawn from `rng`).
pub(super) fn humanoid(rng: &mut Rng, spec: Humanoid) -> Vec<Part> {
    let Humanoid {
        x,
        y,
        heading,
        height,
        body,
        jersey,
        state,
    } = spec;
    let (leg, torso_h) = (0.45 * height, 0.3 * height);
    let width = rng.range(0.24, 0.34) * height;
    let depth = rng.range(0.12, 0.18) * height;
    // KidSize legs are 8–10 cm thick; thinner than about 7 cm they would be
    // indistinguishable from a 5 cm line with crossings (see the detector).
    let limb = (rng.range(0.045, 0.065) * height).max(0.045);
    let head = rng.range(0.08, 0.11) * height;
    let stride = if state == 1 {
        rng.range(0.05, 0.12) * height
    } else {
        0.0
    };
    // Built standing at the origin facing +x, then placed.
    let body_material = Material::Solid(body);
    let mut parts = vec![
        cuboid(
            Vec3::new(0.0, 0.0, leg + torso_h / 2.0),
            Mat3::IDENTITY,
            Vec3::new(depth / 2.0, width / 2.0, torso_h / 2.0),
            Material::Solid(jersey),
        ),
        Part {
            shape: Shape::Sphere {
                centre: Vec3::new(0.0, 0.0, leg + torso_h + head * 1.1),
                radius: head,
            },
            material: body_material,
        },
    ];
    for (side, swing) in [(-1.0f32, 1.0f32), (1.0, -1.0)] {
        let hip = Vec3::new(0.0, side * width * 0.25, leg);
        let foot = Vec3::new(swing * stride, side * width * 0.28, limb);
        parts.push(capsule(foot, hip, limb, body_material));
        let shoulder = Vec3::new(0.0, side * (width / 2.0 + limb), leg + torso_h * 0.9);
        let hand = Vec3::new(
            -swing * stride * 0.8,
            side * (width / 2.0 + limb * 1.2),
            leg + torso_h * 0.1,
        );
        parts.push(capsule(hand, shoulder, limb * 0.8, body_material));
    }
    // Fallen: rotated 90° about the body's y axis (on its back or front).
    let tilt = match state {
        2 => Mat3::from_rotation_y(if rng.chance(0.5) { 1.45 } else { -1.45 }),
        _ => Mat3::IDENTITY,
    };
    let placement = Mat3::from_rotation_z(heading) * tilt;
    let lift = if state == 2 { depth / 2.0 + 0.01 } else { 0.0 };
    let offset = Vec3::new(x, y, lift);
    parts
        .into_iter()
        .map(|part| Part {
            shape: match part.shape {
                Shape::Sphere { centre, radius } => Shape::Sphere {
                    centre: placement * centre + offset,
                    radius,
                },
                Shape::Capsule { a, b, radius } => Shape::Capsule {
                    a: placement * a + offset,
                    b: placement * b + offset,
                    radius,
                },
                Shape::Cuboid { centre, axes, half } => Shape::Cuboid {
                    centre: placement * centre + offset,
                    axes: placement * axes,
                    half,
                },
            },
            material: part.material,
        })
        .collect()
}

/// The match ball at field point `(x, y)`.
pub fn ball(x: f32, y: f32) -> Object {
    let part = Part {
        shape: Shape::Sphere {
            centre: Vec3::new(x, y, BALL_RADIUS_M),
            radius: BALL_RADIUS_M,
        },
        material: Material::Football,
    };
    Object::new(Some(Class::Ball), Semantic::Ball, "ball", vec![part], true)
}

/// A labelled robot standing on field point `(x, y)` facing `heading`
/// (`place`), `height` tall, coloured `(body, jersey)`; `state` 0 standing,
/// 1 walking, 2 fallen; proportions drawn from `rng`.
pub fn robot(
    rng: &mut Rng,
    place: (f32, f32, f32),
    height: f32,
    (body, jersey): ([f32; 3], [f32; 3]),
    state: u32,
) -> Object {
    let (x, y, heading) = place;
    let spec = Humanoid {
        x,
        y,
        heading,
        height,
        body,
        jersey,
        state,
    };
    let parts = humanoid(rng, spec);
    let kind = ["robot standing", "robot walking", "robot fallen"][state.min(2) as usize];
    Object::new(Some(Class::Robot), Semantic::Robot, kind, parts, true)
}

/// A human referee (unlabelled obstacle).
pub fn referee(
    rng: &mut Rng,
    x: f32,
    y: f32,
    heading: f32,
    height: f32,
    clothes: [f32; 3],
) -> Object {
    let skin = colour(200, 150, 120);
    let spec = Humanoid {
        x,
        y,
        heading,
        height,
        body: skin,
        jersey: clothes,
        state: 0,
    };
    let mut parts = humanoid(rng, spec);
    for part in parts.iter_mut().skip(2) {
        part.material = Material::Solid(clothes);
    }
    Object::new(None, Semantic::OtherObstacle, "referee", parts, true)
}
