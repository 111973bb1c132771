//! The field: its markings and size per league, and the goals.

use glam::Vec3;

use super::bodies::capsule;
use super::look::colour;
use super::{Class, Material, Object, Scatter, Semantic};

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
