//! The world: a RoboCup Humanoid KidSize field (9 × 6 m, 5 cm lines, centre
//! circle, goal and penalty areas, penalty marks), goals, the ball, distractor
//! balls, humanoid robots of several builds, colours and states, a referee,
//! and the hall around the field. Everything in the field frame (metres, x
//! towards the opponent goal, z up); [`sample_scene`] draws one at random.
//!
//! This module holds the scene's types and the sampler; `field` the
//! markings, sizes and goals of each league, `bodies` the ball, robots and
//! referee, `look` the lighting and sensor effects.

mod bodies;
mod field;
mod look;

use glam::Vec3;

use super::rng::Rng;
use super::shapes::Shape;

pub use bodies::{ball, referee, robot};
use bodies::{humanoid, Humanoid};
pub use field::*;
pub use look::*;

/// Detection classes, in YOLO/COCO order.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Class {
    /// The match ball.
    Ball,
    /// A goal post.
    Goalpost,
    /// A humanoid robot.
    Robot,
}

impl Class {
    /// All classes in id order.
    pub const ALL: [Class; 3] = [Class::Ball, Class::Goalpost, Class::Robot];

    /// The class name in labels.
    pub fn name(self) -> &'static str {
        match self {
            Self::Ball => "ball",
            Self::Goalpost => "goalpost",
            Self::Robot => "robot",
        }
    }

    /// The 0-based id (YOLO), COCO uses id + 1.
    pub fn id(self) -> usize {
        self as usize
    }
}

/// Per-pixel classes of the label image.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[repr(u8)]
pub enum Semantic {
    /// Field carpet.
    Field = 0,
    /// A field line.
    Line = 1,
    /// The match ball.
    Ball = 2,
    /// A goal post or crossbar.
    Goal = 3,
    /// A robot.
    Robot = 4,
    /// Another obstacle on the field (referee, distractor ball).
    OtherObstacle = 5,
    /// Outside the field: floor, walls, people, sky.
    Background = 6,
}

/// Surface appearance.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Material {
    /// One colour, linear RGB 0..1.
    Solid([f32; 3]),
    /// A football: white with black pentagon-like patches.
    Football,
}

/// One part of an object.
#[derive(Clone, Copy, Debug)]
pub struct Part {
    /// Its shape.
    pub shape: Shape,
    /// Its look.
    pub material: Material,
}

/// An object of the scene: a labelled thing or an unlabelled obstacle.
#[derive(Clone, Debug)]
pub struct Object {
    /// The detection class, `None` for unlabelled objects.
    pub class: Option<Class>,
    /// Its class in the label image.
    pub semantic: Semantic,
    /// Its parts.
    pub parts: Vec<Part>,
    /// Reference position (centre of the footprint, or of the ball), field frame.
    pub position: Vec3,
    /// Size: (length, width, height) of its bounding box, metres.
    pub size: Vec3,
    /// What it is, in words ("robot standing", "distractor ball"…).
    pub kind: String,
    /// Whether it stands on the field and blocks the way (ground-truth footprint).
    pub obstacle: bool,
    /// A sphere around all parts (culling).
    pub bounds: (Vec3, f32),
}

impl Object {
    /// An object from its parts; position, size and bounds follow from them.
    pub fn new(
        class: Option<Class>,
        semantic: Semantic,
        kind: &str,
        parts: Vec<Part>,
        obstacle: bool,
    ) -> Self {
        let (mut low, mut high) = (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY));
        for part in &parts {
            for axis in [Vec3::X, Vec3::Y, Vec3::Z] {
                low = low.min(part.shape.support(-axis));
                high = high.max(part.shape.support(axis));
            }
        }
        let centre = (low + high) * 0.5;
        let radius = parts
            .iter()
            .map(|p| {
                let (c, r) = p.shape.bounding_sphere();
                (c - centre).length() + r
            })
            .fold(0.0, f32::max);
        Self {
            class,
            semantic,
            parts,
            position: Vec3::new(
                centre.x,
                centre.y,
                if class == Some(Class::Ball) {
                    centre.z
                } else {
                    0.0
                },
            ),
            size: high - low,
            kind: kind.to_owned(),
            obstacle,
            bounds: (centre, radius),
        }
    }
}

/// A whole scene.
#[derive(Clone, Debug)]
pub struct Scene {
    /// Field lines.
    pub markings: Vec<Marking>,
    /// Objects.
    pub objects: Vec<Object>,
    /// Lighting and camera effects.
    pub look: Look,
}

/// The field point at the image centre, where most objects are placed.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LookAt {
    /// Field x, metres.
    pub x: f32,
    /// Field y, metres.
    pub y: f32,
    /// Its distance from the point under the camera, metres.
    pub distance_m: f32,
}

/// How far objects are spread around the [`LookAt`] point: a normal
/// distribution whose σ is a share of the point's distance, within bounds,
/// so that a narrow camera looking down at its feet gets its objects in view.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Scatter {
    /// σ per metre of the look-at point's distance.
    pub share: f32,
    /// Smallest σ, metres.
    pub min_m: f32,
    /// Largest σ, metres.
    pub max_m: f32,
}

impl Scatter {
    /// σ, metres, around a look-at point `distance_m` away.
    pub fn sigma(&self, distance_m: f32) -> f32 {
        (self.share * distance_m).clamp(self.min_m, self.max_m)
    }
}

/// A point on the field near where the camera looks, or anywhere on it.
fn place(rng: &mut Rng, look_at: Option<LookAt>, scatter: Scatter) -> (f32, f32) {
    let (hx, hy) = (FIELD_LENGTH_M / 2.0, FIELD_WIDTH_M / 2.0);
    match look_at {
        Some(at) if rng.chance(0.7) => {
            let sigma = scatter.sigma(at.distance_m);
            (
                (at.x + rng.normal() * sigma).clamp(-hx - 0.5, hx + 0.5),
                (at.y + rng.normal() * sigma).clamp(-hy - 0.5, hy + 0.5),
            )
        }
        _ => (rng.range(-hx, hx), rng.range(-hy, hy)),
    }
}

/// Distractor balls a frame may hold at most: unlabelled balls of other
/// sizes (4–8 cm or 15–30 cm radius), some with the ball's pattern.
pub const MAX_DISTRACTORS: u32 = 2;

/// Samples the objects and the look of a frame. `look_at` is the field point
/// at the image centre, if the camera sees the ground there, so that most
/// objects land in view. Each frame draws 0 to [`MAX_DISTRACTORS`]
/// distractor balls and keeps at most `distractors` of them: the draws are
/// made either way, so every other object and the look are the same for
/// any `distractors` (a set without distractors is the same scenes without
/// them). The `league` sets the ball, goals, markings and robots.
pub fn sample_scene(
    rng: &mut Rng,
    look_at: Option<LookAt>,
    distractors: u32,
    league: League,
) -> Scene {
    let spec = league.spec();
    let mut objects = goals_for(league);
    if rng.chance(0.85) {
        let (x, y) = place(rng, look_at, spec.scatter);
        let ball = Part {
            shape: Shape::Sphere {
                centre: Vec3::new(x, y, spec.ball_radius_m),
                radius: spec.ball_radius_m,
            },
            material: Material::Football,
        };
        objects.push(Object::new(
            Some(Class::Ball),
            Semantic::Ball,
            "ball",
            vec![ball],
            true,
        ));
    }
    for k in 0..rng.below(MAX_DISTRACTORS + 1) {
        let (x, y) = place(rng, look_at, spec.scatter);
        // Sizes away from the real ball's, some with the same pattern: size is
        // the cue that tells them apart.
        let [(small_low, small_high), (large_low, large_high)] = spec.distractor_radius_m;
        let radius = if rng.chance(0.5) {
            rng.range(small_low, small_high)
        } else {
            rng.range(large_low, large_high)
        };
        let material = match rng.below(4) {
            0 => Material::Football,
            1 => Material::Solid(colour(220, 40, 30)),
            2 => Material::Solid(colour(250, 200, 30)),
            _ => Material::Solid(colour(40, 90, 220)),
        };
        let part = Part {
            shape: Shape::Sphere {
                centre: Vec3::new(x, y, radius),
                radius,
            },
            material,
        };
        if k < distractors {
            objects.push(Object::new(
                None,
                Semantic::OtherObstacle,
                "distractor ball",
                vec![part],
                true,
            ));
        }
    }
    let palette = match league {
        League::KidSize => [
            colour(25, 25, 28),
            colour(225, 225, 230),
            colour(70, 70, 80),
            colour(180, 60, 40),
        ],
        // NAO plastic: white and light or dark grey.
        League::Spl => [
            colour(230, 230, 232),
            colour(215, 215, 220),
            colour(150, 150, 158),
            colour(95, 95, 102),
        ],
    };
    let jerseys = [
        colour(200, 30, 30),
        colour(30, 60, 200),
        colour(240, 140, 20),
        colour(130, 30, 160),
        colour(20, 20, 20),
        colour(235, 235, 235),
    ];
    for _ in 0..rng.below(5) {
        let (x, y) = place(rng, look_at, spec.scatter);
        let height = rng.range(spec.robot_height_m.0, spec.robot_height_m.1);
        let state = match rng.below(10) {
            0 | 1 => 2,
            2..=5 => 1,
            _ => 0,
        };
        let body = palette[rng.below(palette.len() as u32) as usize];
        // An SPL robot always wears its team's jersey.
        let coloured = rng.chance(0.6) || league == League::Spl;
        let jersey = if coloured {
            jerseys[rng.below(jerseys.len() as u32) as usize]
        } else {
            body
        };
        let heading = rng.range(-core::f32::consts::PI, core::f32::consts::PI);
        objects.push(robot(rng, (x, y, heading), height, (body, jersey), state));
    }
    if rng.chance(0.3) {
        let (x, y) = place(rng, look_at, spec.scatter);
        let height = rng.range(1.6, 1.9);
        let clothes = if rng.chance(0.5) {
            colour(20, 20, 20)
        } else {
            colour(230, 200, 40)
        };
        let heading = rng.range(-core::f32::consts::PI, core::f32::consts::PI);
        objects.push(referee(rng, x, y, heading, height, clothes));
    }
    // People around the hall, outside the carpet.
    for _ in 0..rng.below(6) {
        let side = rng.below(4);
        let along = rng.range(-1.0, 1.0);
        let (x, y) = match side {
            0 => (
                FIELD_LENGTH_M / 2.0 + BORDER_M + rng.range(0.5, 2.0),
                along * 4.0,
            ),
            1 => (
                -(FIELD_LENGTH_M / 2.0 + BORDER_M + rng.range(0.5, 2.0)),
                along * 4.0,
            ),
            2 => (
                along * 5.5,
                FIELD_WIDTH_M / 2.0 + BORDER_M + rng.range(0.5, 2.0),
            ),
            _ => (
                along * 5.5,
                -(FIELD_WIDTH_M / 2.0 + BORDER_M + rng.range(0.5, 2.0)),
            ),
        };
        let shirt = colour(
            rng.below(256) as u8,
            rng.below(256) as u8,
            rng.below(256) as u8,
        );
        let heading = rng.range(-core::f32::consts::PI, core::f32::consts::PI);
        let height = rng.range(1.5, 1.9);
        let spec = Humanoid {
            x,
            y,
            heading,
            height,
            body: colour(190, 140, 110),
            jersey: shirt,
            state: 0,
        };
        let parts = humanoid(rng, spec);
        objects.push(Object::new(
            None,
            Semantic::Background,
            "spectator",
            parts,
            false,
        ));
    }
    let temperature = rng.range(-1.0, 1.0);
    let elevation = rng.range(0.6, 1.5);
    let azimuth = rng.range(-core::f32::consts::PI, core::f32::consts::PI);
    let look = Look {
        exposure: rng.range(0.55, 1.3),
        white_balance: [1.0 + 0.15 * temperature, 1.0, 1.0 - 0.15 * temperature],
        light_direction: Vec3::new(
            libm::cosf(azimuth) * libm::cosf(elevation),
            libm::sinf(azimuth) * libm::cosf(elevation),
            libm::sinf(elevation),
        ),
        ambient: rng.range(0.35, 0.7),
        noise_sigma: rng.range(0.5, 5.0),
        vignetting: rng.range(0.0, 0.35),
        motion_blur_px: if rng.chance(0.15) {
            1 + rng.below(6)
        } else {
            0
        },
        jpeg_quality: if rng.chance(0.3) {
            Some(60 + rng.below(35) as u8)
        } else {
            None
        },
        carpet_tint: [
            rng.range(0.85, 1.15),
            rng.range(0.9, 1.1),
            rng.range(0.85, 1.15),
        ],
        texture_seed: rng.next_u64() as u32,
        gamma: 1.0,
        defocus_sigma_px: 0.0,
        chroma_noise: 0.0,
        sensor_divisor: 1,
    };
    Scene {
        markings: field_markings_for(league),
        objects,
        look,
    }
}
