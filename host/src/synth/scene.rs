//! The world: a RoboCup Humanoid KidSize field (9 × 6 m, 5 cm lines, centre
//! circle, goal and penalty areas, penalty marks), goals, the ball, distractor
//! balls, humanoid robots of several builds, colours and states, a referee,
//! and the hall around the field. Everything in the field frame (metres, x
//! towards the opponent goal, z up); [`sample_scene`] draws one at random.

use glam::{Mat3, Vec3};

use super::rng::Rng;
use super::shapes::Shape;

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

/// A field line: a segment or a circular arc, 5 cm wide.
#[derive(Clone, Copy, Debug)]
pub enum Marking {
    /// From `(x0, y0)` to `(x1, y1)`.
    Segment(f32, f32, f32, f32),
    /// Centre and radius (a full circle).
    Circle(f32, f32, f32),
    /// A filled cross of arm length `s` (the penalty mark and the centre mark).
    Cross(f32, f32, f32),
}

/// Line width, metres.
pub const LINE_WIDTH_M: f32 = 0.05;

impl Marking {
    /// Whether field point `(x, y)` is on the line.
    pub fn covers(&self, x: f32, y: f32) -> bool {
        let half = LINE_WIDTH_M / 2.0;
        match *self {
            Self::Segment(x0, y0, x1, y1) => {
                let (dx, dy) = (x1 - x0, y1 - y0);
                let t = (((x - x0) * dx + (y - y0) * dy) / (dx * dx + dy * dy)).clamp(0.0, 1.0);
                (x - x0 - t * dx).powi(2) + (y - y0 - t * dy).powi(2) <= half * half
            }
            Self::Circle(cx, cy, r) => {
                (libm::sqrtf((x - cx).powi(2) + (y - cy).powi(2)) - r).abs() <= half
            }
            Self::Cross(cx, cy, s) => {
                let (dx, dy) = ((x - cx).abs(), (y - cy).abs());
                (dx <= half && dy <= s / 2.0) || (dy <= half && dx <= s / 2.0)
            }
        }
    }
}

/// Field dimensions (RoboCup Humanoid KidSize).
pub const FIELD_LENGTH_M: f32 = 9.0;
/// Field width.
pub const FIELD_WIDTH_M: f32 = 6.0;
/// Carpet beyond the outer lines.
pub const BORDER_M: f32 = 1.0;
/// Goal width between post centres.
pub const GOAL_WIDTH_M: f32 = 2.6;
/// Goal height.
pub const GOAL_HEIGHT_M: f32 = 1.2;
/// Post diameter.
pub const POST_DIAMETER_M: f32 = 0.1;
/// Ball radius (FIFA size 5: 0.11 m, the detector's default).
pub const BALL_RADIUS_M: f32 = crate::detector::KIDSIZE_BALL_RADIUS_M;

/// The league a scene follows: its ball, goals, markings, robots and head
/// cameras. The field (9 × 6 m, 5 cm lines, a centre circle of 1.5 m) is the
/// same in both.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum League {
    /// RoboCup Humanoid KidSize (the paper's): the FIFA size-5 ball, goals
    /// 2.6 × 1.2 m, robots of 0.4–1.0 m in any colours.
    #[default]
    KidSize,
    /// RoboCup Standard Platform League: the 10 cm ball, goals 1.5 × 0.8 m,
    /// NAO-like robots (0.55–0.6 m, white or grey with a coloured jersey)
    /// and NAO head cameras.
    Spl,
}

/// What a [`League`] sets.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LeagueSpec {
    /// The league's name in sidecars and `dataset.yaml`.
    pub name: &'static str,
    /// Ball radius, metres.
    pub ball_radius_m: f32,
    /// Unlabelled distractor balls' radii, metres: a smaller and a larger
    /// range, away from the ball's.
    pub distractor_radius_m: [(f32, f32); 2],
    /// Goal width between post centres, metres.
    pub goal_width_m: f32,
    /// Goal height, metres.
    pub goal_height_m: f32,
    /// Goal area and penalty area, depth × width, metres.
    pub areas_m: [(f32, f32); 2],
    /// Penalty mark distance from the goal line, metres.
    pub penalty_mark_m: f32,
    /// Robot heights, metres.
    pub robot_height_m: (f32, f32),
    /// Head camera heights, metres.
    pub camera_height_m: (f32, f32),
    /// Head camera pitch, degrees down.
    pub camera_pitch_deg: (f32, f32),
    /// How far objects spread around the point the camera looks at, fitted
    /// to the league's default camera.
    pub scatter: Scatter,
}

impl League {
    /// The league's dimensions (KidSize as the renderer always drew it; SPL
    /// from the 2024 rules).
    pub const fn spec(self) -> LeagueSpec {
        match self {
            Self::KidSize => LeagueSpec {
                name: "kidsize",
                ball_radius_m: BALL_RADIUS_M,
                distractor_radius_m: [(0.04, 0.08), (0.15, 0.3)],
                goal_width_m: GOAL_WIDTH_M,
                goal_height_m: GOAL_HEIGHT_M,
                areas_m: [(1.0, 3.0), (2.0, 5.0)],
                penalty_mark_m: 1.5,
                robot_height_m: (0.4, 1.0),
                camera_height_m: (0.35, 0.9),
                camera_pitch_deg: (0.0, 75.0),
                // The wide-angle camera sees metres to either side.
                scatter: Scatter {
                    share: 0.0,
                    min_m: 1.2,
                    max_m: 1.2,
                },
            },
            Self::Spl => LeagueSpec {
                name: "spl",
                ball_radius_m: 0.05,
                distractor_radius_m: [(0.015, 0.03), (0.08, 0.2)],
                goal_width_m: 1.6,
                goal_height_m: 0.8,
                areas_m: [(0.6, 2.2), (1.65, 4.0)],
                penalty_mark_m: 1.3,
                robot_height_m: (0.55, 0.6),
                camera_height_m: (0.42, 0.56),
                camera_pitch_deg: (-5.0, 65.0),
                // A NAO head camera is 56° across: at its feet (0.5 m ahead)
                // it sees ±0.27 m to either side, at 2.4 m ±1.3 m.
                scatter: Scatter {
                    share: 0.5,
                    min_m: 0.25,
                    max_m: 1.2,
                },
            },
        }
    }
}

/// The field's markings (KidSize).
pub fn field_markings() -> Vec<Marking> {
    field_markings_for(League::KidSize)
}

/// The field's markings of a league.
pub fn field_markings_for(league: League) -> Vec<Marking> {
    let spec = league.spec();
    let (hx, hy) = (FIELD_LENGTH_M / 2.0, FIELD_WIDTH_M / 2.0);
    let mut lines = vec![
        Marking::Segment(-hx, -hy, hx, -hy),
        Marking::Segment(-hx, hy, hx, hy),
        Marking::Segment(-hx, -hy, -hx, hy),
        Marking::Segment(hx, -hy, hx, hy),
        Marking::Segment(0.0, -hy, 0.0, hy),
        Marking::Circle(0.0, 0.0, 0.75),
        Marking::Cross(0.0, 0.0, 0.1),
    ];
    for side in [-1.0f32, 1.0] {
        let goal_line = side * hx;
        // KidSize: goal area 1 × 3 m, penalty area 2 × 5 m, penalty mark
        // 1.5 m out.
        for (depth, width) in spec.areas_m {
            let inner = goal_line - side * depth;
            lines.push(Marking::Segment(
                goal_line,
                -width / 2.0,
                inner,
                -width / 2.0,
            ));
            lines.push(Marking::Segment(goal_line, width / 2.0, inner, width / 2.0));
            lines.push(Marking::Segment(inner, -width / 2.0, inner, width / 2.0));
        }
        lines.push(Marking::Cross(
            goal_line - side * spec.penalty_mark_m,
            0.0,
            0.1,
        ));
    }
    lines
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

/// Lighting and sensor effects of one frame.
#[derive(Clone, Copy, Debug)]
pub struct Look {
    /// Overall exposure multiplier.
    pub exposure: f32,
    /// Per-channel gain of the light's colour temperature.
    pub white_balance: [f32; 3],
    /// Direction towards the main light (unit, z up).
    pub light_direction: Vec3,
    /// Share of light that is ambient (no shadow).
    pub ambient: f32,
    /// Gaussian sensor noise, 8-bit levels.
    pub noise_sigma: f32,
    /// Darkening at the image corners, 0..1.
    pub vignetting: f32,
    /// Horizontal motion blur length, pixels (0: none).
    pub motion_blur_px: u32,
    /// JPEG quality to pass the frame through (`None`: lossless).
    pub jpeg_quality: Option<u8>,
    /// Carpet hue variation (seed-dependent).
    pub carpet_tint: [f32; 3],
    /// Seed of the texture hash.
    pub texture_seed: u32,
    /// Tone curve: the 8-bit value is `255 · v^gamma` of the exposed linear
    /// value `v` (1: linear).
    pub gamma: f32,
    /// Gaussian defocus blur, pixels (0: sharp).
    pub defocus_sigma_px: f32,
    /// Low-frequency colour noise (blotches about 8 px across), 8-bit levels
    /// per channel (0: none).
    pub chroma_noise: f32,
    /// A sensor this many times coarser: the frame is averaged over blocks
    /// of this side and interpolated back (1: none).
    pub sensor_divisor: u32,
}

fn colour(r: u8, g: u8, b: u8) -> [f32; 3] {
    [r as f32 / 255.0, g as f32 / 255.0, b as f32 / 255.0]
}

fn capsule(a: Vec3, b: Vec3, radius: f32, material: Material) -> Part {
    Part {
        shape: Shape::Capsule { a, b, radius },
        material,
    }
}

fn cuboid(centre: Vec3, axes: Mat3, half: Vec3, material: Material) -> Part {
    Part {
        shape: Shape::Cuboid { centre, axes, half },
        material,
    }
}

/// The two goals: four labelled posts and two unlabelled crossbars
/// (KidSize).
pub fn goals() -> Vec<Object> {
    goals_for(League::KidSize)
}

/// The two goals of a league.
pub fn goals_for(league: League) -> Vec<Object> {
    let LeagueSpec {
        goal_width_m,
        goal_height_m,
        ..
    } = league.spec();
    let white = Material::Solid(colour(240, 240, 240));
    let r = POST_DIAMETER_M / 2.0;
    let mut objects = Vec::new();
    for side in [-1.0f32, 1.0] {
        let x = side * (FIELD_LENGTH_M / 2.0 + r);
        for y in [-goal_width_m / 2.0, goal_width_m / 2.0] {
            let post = capsule(Vec3::new(x, y, r), Vec3::new(x, y, goal_height_m), r, white);
            objects.push(Object::new(
                Some(Class::Goalpost),
                Semantic::Goal,
                "goal post",
                vec![post],
                true,
            ));
        }
        let bar = capsule(
            Vec3::new(x, -goal_width_m / 2.0, goal_height_m),
            Vec3::new(x, goal_width_m / 2.0, goal_height_m),
            r,
            white,
        );
        objects.push(Object::new(
            None,
            Semantic::Goal,
            "crossbar",
            vec![bar],
            false,
        ));
    }
    objects
}

/// Where and what a humanoid is.
struct Humanoid {
    /// Field position of its feet.
    x: f32,
    y: f32,
    /// Facing, radians.
    heading: f32,
    /// Standing height, metres.
    height: f32,
    /// Limb and head colour.
    body: [f32; 3],
    /// Torso colour.
    jersey: [f32; 3],
    /// 0 standing, 1 walking, 2 fallen.
    state: u32,
}

/// The parts of a humanoid (proportions drawn from `rng`).
fn humanoid(rng: &mut Rng, spec: Humanoid) -> Vec<Part> {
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

/// An 8-bit sRGB colour as the renderer's 0..1 triple.
pub fn rgb(r: u8, g: u8, b: u8) -> [f32; 3] {
    colour(r, g, b)
}

impl Look {
    /// Even hall lighting, little noise, no blur or JPEG: the fixtures' look.
    pub fn plain() -> Self {
        Self {
            exposure: 1.0,
            white_balance: [1.0; 3],
            light_direction: Vec3::new(0.3, 0.2, 0.93).normalize(),
            ambient: 0.55,
            noise_sigma: 1.0,
            vignetting: 0.1,
            motion_blur_px: 0,
            jpeg_quality: None,
            carpet_tint: [1.0; 3],
            texture_seed: 11,
            gamma: 1.0,
            defocus_sigma_px: 0.0,
            chroma_noise: 0.0,
            sensor_divisor: 1,
        }
    }

    /// Domain randomisation of real cameras and venues (`synth
    /// --randomise`), each effect on its own share of frames, drawn from
    /// `rng` (a stream of its own, so the scene is the same with or without):
    /// - 35 %: a colour cast, green, blue, yellow or magenta, 8–30 %;
    /// - 40 %: a tone curve, gamma 0.65–1.5;
    /// - 20 %: hard sunlight: ambient light 0.08–0.2 (sharp, dark shadows)
    ///   and exposure × 1.3–1.9 (saturated highlights);
    /// - 15 %: under- (× 0.45–0.7) or overexposure (× 1.3–1.6);
    /// - 20 %: defocus, σ 0.6–1.8 px;
    /// - 30 %: chroma noise, 2–8 levels;
    /// - 20 %: a coarser sensor, blocks of 2 (3 in a quarter of those),
    ///   interpolated back;
    /// - 30 %: the compression of a head camera's stream, JPEG quality 35–70.
    pub fn randomise(&mut self, rng: &mut Rng) {
        if rng.chance(0.35) {
            let strength = rng.range(0.08, 0.3);
            let cast = match rng.below(4) {
                0 => [1.0 - strength / 2.0, 1.0 + strength, 1.0 - strength / 2.0],
                1 => [1.0 - strength / 2.0, 1.0, 1.0 + strength],
                2 => [1.0 + strength, 1.0 + strength, 1.0 - strength],
                _ => [1.0 + strength, 1.0 - strength / 2.0, 1.0 + strength],
            };
            for (gain, cast) in self.white_balance.iter_mut().zip(cast) {
                *gain *= cast;
            }
        }
        if rng.chance(0.4) {
            self.gamma = rng.range(0.65, 1.5);
        }
        if rng.chance(0.2) {
            self.ambient = rng.range(0.08, 0.2);
            self.exposure *= rng.range(1.3, 1.9);
        }
        if rng.chance(0.15) {
            self.exposure *= if rng.chance(0.5) {
                rng.range(0.45, 0.7)
            } else {
                rng.range(1.3, 1.6)
            };
        }
        if rng.chance(0.2) {
            self.defocus_sigma_px = rng.range(0.6, 1.8);
        }
        if rng.chance(0.3) {
            self.chroma_noise = rng.range(2.0, 8.0);
        }
        if rng.chance(0.2) {
            self.sensor_divisor = if rng.chance(0.25) { 3 } else { 2 };
        }
        if rng.chance(0.3) {
            self.jpeg_quality = Some(35 + rng.below(36) as u8);
        }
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
