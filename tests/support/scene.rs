//! Box-shaped obstacles on the real field, rendered with `pitchvision
//! synth`'s renderer: exact footprints for measuring foot points in
//! millimetres.

use glam::{Mat3, Vec3};
use pitchvision_core::CameraGeometry;
use pitchvision_host::synth::render::{render, RenderSetup};
use pitchvision_host::synth::scene::{
    field_markings, goals, Look, Material, Object, Part, Scene, Semantic,
};
use pitchvision_host::synth::shapes::Shape;

/// An axis-aligned box standing on the field, in the robot's ground frame
/// (the robot faces the field's +x).
#[derive(Clone, Copy, Debug)]
pub struct Block {
    /// Footprint, metres: x from `x_min` to `x_max`.
    pub x_min: f32,
    /// See `x_min`.
    pub x_max: f32,
    /// Footprint, metres: y from `y_min` to `y_max`.
    pub y_min: f32,
    /// See `y_min`.
    pub y_max: f32,
    /// Height, metres.
    pub height: f32,
    /// Colour, 8-bit RGB.
    pub colour: [u8; 3],
}

impl Block {
    /// A `size × size` block of `height` centred at `(x, y)`.
    pub fn square(x: f32, y: f32, size: f32, height: f32, colour: [u8; 3]) -> Self {
        Self {
            x_min: x - size / 2.0,
            x_max: x + size / 2.0,
            y_min: y - size / 2.0,
            y_max: y + size / 2.0,
            height,
            colour,
        }
    }

    /// Whether the segment from `camera` to the ground point `(x, y)` passes
    /// through the box higher than `above_m`: the pixel of that ground
    /// point sees the box's body, not the carpet (slab intersection).
    pub fn hides(&self, camera: Vec3, x: f32, y: f32, above_m: f32) -> bool {
        let end = Vec3::new(x, y, 0.0);
        let direction = end - camera;
        let (mut enter, mut leave) = (0.0f32, 1.0f32);
        let slabs = [
            (camera.x, direction.x, self.x_min, self.x_max),
            (camera.y, direction.y, self.y_min, self.y_max),
            (camera.z, direction.z, above_m, self.height),
        ];
        for (origin, delta, low, high) in slabs {
            if delta.abs() < 1e-9 {
                if origin < low || origin > high {
                    return false;
                }
                continue;
            }
            let (a, b) = ((low - origin) / delta, (high - origin) / delta);
            enter = enter.max(a.min(b));
            leave = leave.min(a.max(b));
        }
        enter < leave
    }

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
}

/// Renders an RGB8 frame: the field and goals seen by a robot at field
/// `(robot_x, robot_y)` facing +x, with `blocks` placed relative to it.
pub fn render_blocks(
    geometry: &CameraGeometry,
    robot_x: f32,
    robot_y: f32,
    blocks: &[Block],
) -> Vec<u8> {
    let mut objects = goals();
    for block in blocks {
        let centre = Vec3::new(
            robot_x + (block.x_min + block.x_max) / 2.0,
            robot_y + (block.y_min + block.y_max) / 2.0,
            block.height / 2.0,
        );
        let half = Vec3::new(
            (block.x_max - block.x_min) / 2.0,
            (block.y_max - block.y_min) / 2.0,
            block.height / 2.0,
        );
        let [r, g, b] = block.colour;
        let part = Part {
            shape: Shape::Cuboid {
                centre,
                axes: Mat3::IDENTITY,
                half,
            },
            material: Material::Solid([r as f32 / 255.0, g as f32 / 255.0, b as f32 / 255.0]),
        };
        objects.push(Object::new(
            None,
            Semantic::OtherObstacle,
            "block",
            vec![part],
            true,
        ));
    }
    let scene = Scene {
        markings: field_markings(),
        objects,
        look: Look::plain(),
    };
    let setup = RenderSetup::new(geometry, 2, &scene.markings);
    render(&scene, geometry, (robot_x, robot_y, 0.0), &setup, 1, 2).rgb
}
