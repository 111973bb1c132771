//! A small ray caster for test frames with exact ground truth, until the
//! renderer (`pitchvision synth`) lands: a green field with 5 cm white lines,
//! a centre circle and a penalty mark, and box-shaped obstacles standing on
//! it, seen through a core [`CameraGeometry`] (distortion included). 2×2
//! supersampling, a deterministic carpet texture.

use pitchvision_core::{CameraGeometry, Ground, Pixel, Point2, Point3};

/// An axis-aligned box on the field (ground frame), e.g. a robot's body.
#[derive(Clone, Copy, Debug)]
pub struct Block {
    /// Footprint, metres: x from `x_min` to `x_max`, y from `y_min` to `y_max`.
    pub x_min: f32,
    /// See `x_min`.
    pub x_max: f32,
    /// See `x_min`.
    pub y_min: f32,
    /// See `x_min`.
    pub y_max: f32,
    /// Height, metres.
    pub height: f32,
    /// Colour, RGB.
    pub colour: [u8; 3],
}

impl Block {
    /// Distance from a ground point to the footprint rectangle's boundary.
    pub fn distance_to_footprint(&self, x: f32, y: f32) -> f32 {
        let dx = (self.x_min - x).max(x - self.x_max);
        let dy = (self.y_min - y).max(y - self.y_max);
        if dx <= 0.0 && dy <= 0.0 {
            dx.max(dy).abs()
        } else {
            dx.max(0.0).hypot(dy.max(0.0))
        }
    }

    /// Ray parameter of the first hit of `origin + t·direction`, if any.
    fn hit(&self, origin: [f32; 3], direction: [f32; 3]) -> Option<f32> {
        let bounds = [
            (self.x_min, self.x_max),
            (self.y_min, self.y_max),
            (0.0, self.height),
        ];
        let (mut near, mut far) = (0.0f32, f32::INFINITY);
        for axis in 0..3 {
            let (low, high) = bounds[axis];
            if direction[axis].abs() < 1e-12 {
                if origin[axis] < low || origin[axis] > high {
                    return None;
                }
                continue;
            }
            let t1 = (low - origin[axis]) / direction[axis];
            let t2 = (high - origin[axis]) / direction[axis];
            near = near.max(t1.min(t2));
            far = far.min(t1.max(t2));
        }
        (near <= far).then_some(near)
    }
}

/// A field line: a segment (two ground points) or a circle.
#[derive(Clone, Copy, Debug)]
pub enum Marking {
    /// Segment from `(x0, y0)` to `(x1, y1)`.
    Segment(f32, f32, f32, f32),
    /// Circle around `(x, y)` of radius `r`.
    Circle(f32, f32, f32),
    /// A filled square of side `s` around `(x, y)` (the penalty mark).
    Spot(f32, f32, f32),
}

impl Marking {
    fn covers(&self, x: f32, y: f32, half_width: f32) -> bool {
        match *self {
            Self::Segment(x0, y0, x1, y1) => {
                let (dx, dy) = (x1 - x0, y1 - y0);
                let t = (((x - x0) * dx + (y - y0) * dy) / (dx * dx + dy * dy)).clamp(0.0, 1.0);
                (x - x0 - t * dx).hypot(y - y0 - t * dy) <= half_width
            }
            Self::Circle(cx, cy, r) => ((x - cx).hypot(y - cy) - r).abs() <= half_width,
            Self::Spot(cx, cy, s) => (x - cx).abs() <= s / 2.0 && (y - cy).abs() <= s / 2.0,
        }
    }
}

/// A scene: markings of 5 cm lines and blocks.
#[derive(Clone, Debug, Default)]
pub struct Scene {
    /// Field lines.
    pub markings: Vec<Marking>,
    /// Obstacles.
    pub blocks: Vec<Block>,
}

fn texture(x: f32, y: f32) -> i32 {
    // A deterministic hash of the 2 cm carpet cell: ±8 levels of variation.
    let (i, j) = ((x * 50.0).floor() as i64, (y * 50.0).floor() as i64);
    let h = (i.wrapping_mul(73_856_093) ^ j.wrapping_mul(19_349_663)) as u64;
    let h = h.wrapping_mul(0x9E37_79B9_7F4A_7C15) >> 60;
    h as i32 - 8
}

impl Scene {
    fn colour(&self, geometry: &CameraGeometry, pixel: Point2<Pixel>) -> [f32; 3] {
        const SKY: [f32; 3] = [120.0, 118.0, 130.0];
        let Ok(ray) = geometry.model().ray(pixel) else {
            return SKY;
        };
        let camera_to_ground = geometry.pose().camera_to_ground();
        let direction = camera_to_ground.rotate(ray);
        let origin = camera_to_ground.translation();
        let ground_t = if direction.z < 0.0 {
            -origin.z / direction.z
        } else {
            f32::INFINITY
        };
        let (o, d) = (origin.to_array(), direction.to_array());
        let hit = self
            .blocks
            .iter()
            .filter_map(|b| b.hit(o, d).map(|t| (t, b)))
            .min_by(|a, b| a.0.total_cmp(&b.0));
        if let Some((t, block)) = hit {
            if t < ground_t {
                let shade = 1.0 - 0.1 * ((origin.z + t * direction.z) / block.height.max(1e-3));
                return block.colour.map(|c| c as f32 * shade);
            }
        }
        if !ground_t.is_finite() {
            return SKY;
        }
        let point: Point3<Ground> = Point3::from_vec(origin + direction * ground_t);
        if self
            .markings
            .iter()
            .any(|m| m.covers(point.x(), point.y(), 0.025))
        {
            return [235.0, 235.0, 228.0];
        }
        let t = texture(point.x(), point.y()) as f32;
        [45.0 + t, 140.0 + 2.0 * t, 55.0 + t]
    }

    /// Renders an RGB8 frame of the camera's size.
    pub fn render(&self, geometry: &CameraGeometry) -> Vec<u8> {
        let intrinsics = geometry.model().intrinsics();
        let (width, height) = (intrinsics.width, intrinsics.height);
        let mut frame = Vec::with_capacity((width * height * 3) as usize);
        for v in 0..height {
            for u in 0..width {
                let mut sum = [0.0f32; 3];
                for (du, dv) in [(-0.25, -0.25), (0.25, -0.25), (-0.25, 0.25), (0.25, 0.25)] {
                    let c = self.colour(geometry, Point2::new(u as f32 + du, v as f32 + dv));
                    for k in 0..3 {
                        sum[k] += c[k];
                    }
                }
                frame.extend(sum.map(|s| (s / 4.0).round().clamp(0.0, 255.0) as u8));
            }
        }
        frame
    }
}

/// The markings of a 9 × 6 m field seen from a robot at `(robot_x, robot_y)`
/// of the field, facing +x: halfway line, touch lines, centre circle and a
/// penalty mark, in the robot's ground frame.
pub fn field_markings(robot_x: f32, robot_y: f32) -> Vec<Marking> {
    let at = |x: f32, y: f32| (x - robot_x, y - robot_y);
    let segment = |a: (f32, f32), b: (f32, f32)| {
        let (a, b) = (at(a.0, a.1), at(b.0, b.1));
        Marking::Segment(a.0, a.1, b.0, b.1)
    };
    let centre = at(0.0, 0.0);
    let penalty = at(3.0, 0.0);
    vec![
        segment((0.0, -3.0), (0.0, 3.0)),
        segment((-4.5, 3.0), (4.5, 3.0)),
        segment((-4.5, -3.0), (4.5, -3.0)),
        segment((4.5, -3.0), (4.5, 3.0)),
        Marking::Circle(centre.0, centre.1, 0.75),
        Marking::Spot(penalty.0, penalty.1, 0.1),
    ]
}
