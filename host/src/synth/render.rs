//! The ray caster: one ray per sample (`supersample²` per pixel) through the
//! core camera model (distortion included), nearest hit among the objects,
//! the field plane and the hall, simple shading with a soft shadow from the
//! main light, then the sensor: exposure, white balance, vignetting, motion
//! blur, noise and optional JPEG.
//!
//! Besides the RGB frame it records, per pixel, the semantic class and the
//! visible object, and per object how many samples see it (visible) and how
//! many would see it without occluders (silhouette), so boxes and visible
//! fractions are exact to the sample.

use glam::{Mat3, Vec3};
use pitchvision_core::{CameraGeometry, Point2};

use super::scene::{
    Marking, Material, Object, Scene, Semantic, BORDER_M, FIELD_LENGTH_M, FIELD_WIDTH_M,
};
use super::shapes::{may_hit, Ray};

/// What a run computes once: the unit ray direction in the camera frame of
/// every sample of every pixel (undistortion is the costly part), and the
/// field's markings bucketed on a grid.
pub struct RenderSetup {
    width: u32,
    height: u32,
    supersample: u32,
    directions: Vec<Option<Vec3>>,
    markings: MarkingGrid,
}

impl RenderSetup {
    /// The setup of a camera model with `supersample × supersample` samples
    /// per pixel, for a field with `markings`.
    pub fn new(geometry: &CameraGeometry, supersample: u32, markings: &[Marking]) -> Self {
        let model = geometry.model();
        let (width, height) = (model.intrinsics().width, model.intrinsics().height);
        let s = supersample.max(1);
        let mut directions = Vec::with_capacity((width * height * s * s) as usize);
        for v in 0..height {
            for u in 0..width {
                for j in 0..s {
                    for i in 0..s {
                        let (du, dv) = sample_offset(i, j, s);
                        let ray = model.ray(Point2::new(u as f32 + du, v as f32 + dv)).ok();
                        directions.push(ray.map(|r| r.normalize()));
                    }
                }
            }
        }
        Self {
            width,
            height,
            supersample: s,
            directions,
            markings: MarkingGrid::new(markings),
        }
    }

    /// Samples per pixel along each axis.
    pub fn supersample(&self) -> u32 {
        self.supersample
    }
}

/// Offset of sample `(i, j)` from the pixel centre, pixels.
fn sample_offset(i: u32, j: u32, s: u32) -> (f32, f32) {
    (
        (i as f32 + 0.5) / s as f32 - 0.5,
        (j as f32 + 0.5) / s as f32 - 0.5,
    )
}

/// What the renderer produced for one frame.
pub struct Rendered {
    /// Width, pixels.
    pub width: u32,
    /// Height, pixels.
    pub height: u32,
    /// RGB8, row-major.
    pub rgb: Vec<u8>,
    /// [`Semantic`] per pixel (the sample nearest the pixel centre).
    pub semantic: Vec<u8>,
    /// Per object: samples where it is the nearest surface.
    pub visible_samples: Vec<u32>,
    /// Per object: samples whose ray meets it, occluded or not.
    pub silhouette_samples: Vec<u32>,
    /// Per object: extent of its visible samples, COCO pixel-edge coordinates
    /// `[x_min, y_min, x_max, y_max]` (the image spans `0..width`).
    pub visible_extent: Vec<Option<[f32; 4]>>,
}

/// A 32-bit hash of integers (texture, noise, light jitter).
fn hash(a: u32, b: u32, c: u32) -> u32 {
    let mut h =
        a.wrapping_mul(0x8DA6_B343) ^ b.wrapping_mul(0xD816_3841) ^ c.wrapping_mul(0xCB1A_B31F);
    h ^= h >> 16;
    h = h.wrapping_mul(0x7FEB_352D);
    h ^= h >> 15;
    h = h.wrapping_mul(0x846C_A68B);
    h ^ (h >> 16)
}

fn unit_hash(a: u32, b: u32, c: u32) -> f32 {
    (hash(a, b, c) >> 8) as f32 / (1u32 << 24) as f32
}

/// Smooth value noise on a grid of `cell` metres, in [0, 1].
fn value_noise(x: f32, y: f32, cell: f32, seed: u32) -> f32 {
    let (gx, gy) = (x / cell, y / cell);
    let (ix, iy) = (libm::floorf(gx), libm::floorf(gy));
    let (fx, fy) = (gx - ix, gy - iy);
    let (sx, sy) = (fx * fx * (3.0 - 2.0 * fx), fy * fy * (3.0 - 2.0 * fy));
    let corner =
        |dx: i32, dy: i32| unit_hash((ix as i32 + dx) as u32, (iy as i32 + dy) as u32, seed);
    let top = corner(0, 0) + (corner(1, 0) - corner(0, 0)) * sx;
    let bottom = corner(0, 1) + (corner(1, 1) - corner(0, 1)) * sx;
    top + (bottom - top) * sy
}

/// Field markings bucketed on a coarse grid of the carpet, so a ground point
/// tests only the lines near it.
struct MarkingGrid {
    cells: Vec<Vec<usize>>,
    columns: usize,
    rows: usize,
}

const MARKING_CELL_M: f32 = 0.5;
const CARPET_X: f32 = FIELD_LENGTH_M / 2.0 + BORDER_M;
const CARPET_Y: f32 = FIELD_WIDTH_M / 2.0 + BORDER_M;

impl MarkingGrid {
    fn new(markings: &[Marking]) -> Self {
        let columns = (2.0 * CARPET_X / MARKING_CELL_M).ceil() as usize;
        let rows = (2.0 * CARPET_Y / MARKING_CELL_M).ceil() as usize;
        let mut cells = vec![Vec::new(); columns * rows];
        for row in 0..rows {
            for column in 0..columns {
                let x0 = -CARPET_X + column as f32 * MARKING_CELL_M;
                let y0 = -CARPET_Y + row as f32 * MARKING_CELL_M;
                // A marking belongs to a cell when it covers a point of it: test a
                // fine lattice (2.5 cm) over the cell, expanded by the line width.
                for (index, marking) in markings.iter().enumerate() {
                    let steps = 22;
                    let near = (0..=steps).any(|a| {
                        (0..=steps).any(|b| {
                            let x = x0 - 0.03 + (MARKING_CELL_M + 0.06) * a as f32 / steps as f32;
                            let y = y0 - 0.03 + (MARKING_CELL_M + 0.06) * b as f32 / steps as f32;
                            marking.covers(x, y)
                        })
                    });
                    if near {
                        cells[row * columns + column].push(index);
                    }
                }
            }
        }
        Self {
            cells,
            columns,
            rows,
        }
    }

    fn candidates(&self, x: f32, y: f32) -> &[usize] {
        let column = ((x + CARPET_X) / MARKING_CELL_M) as isize;
        let row = ((y + CARPET_Y) / MARKING_CELL_M) as isize;
        if column < 0 || row < 0 || column as usize >= self.columns || row as usize >= self.rows {
            return &[];
        }
        &self.cells[row as usize * self.columns + column as usize]
    }
}

/// Where a ray ends.
struct Surface {
    colour: [f32; 3],
    semantic: Semantic,
    object: Option<usize>,
}

/// The hall: floor z = 0, walls at ±`HALL_X`, ±`HALL_Y`, ceiling `HALL_Z`.
const HALL_X: f32 = 8.5;
const HALL_Y: f32 = 7.0;
const HALL_Z: f32 = 4.0;

struct Tracer<'a> {
    scene: &'a Scene,
    markings: &'a MarkingGrid,
    /// Per object: its shadow disc on the ground (centre x, y and radius).
    shadows: Vec<(usize, f32, f32, f32)>,
}

impl<'a> Tracer<'a> {
    fn nearest_object(
        &self,
        ray: &Ray,
        candidates: &[usize],
        limit: f32,
        silhouettes: Option<&mut [u32]>,
    ) -> Option<(f32, usize, Vec3, Material)> {
        let mut best: Option<(f32, usize, Vec3, Material)> = None;
        let mut silhouettes = silhouettes;
        for &index in candidates {
            let object = &self.scene.objects[index];
            let (centre, radius) = object.bounds;
            if !may_hit(ray, centre, radius) {
                continue;
            }
            let mut object_hit = false;
            for part in &object.parts {
                if let Some(hit) = part.shape.intersect(ray) {
                    object_hit = true;
                    if hit.t < limit && best.is_none_or(|b| hit.t < b.0) {
                        best = Some((hit.t, index, hit.normal, part.material));
                    }
                }
            }
            if object_hit {
                if let Some(counts) = silhouettes.as_deref_mut() {
                    counts[index] += 1;
                }
            }
        }
        best
    }

    /// Whether a shadow ray from ground point `ray.origin` towards the light
    /// meets an object. Objects are first culled by their shadow disc: the
    /// bounding sphere's centre slid along the light to the ground, widened
    /// for the light's jitter.
    fn occluded(&self, ray: &Ray) -> bool {
        self.shadows
            .iter()
            .any(|&(index, shadow_x, shadow_y, reach)| {
                let (dx, dy) = (ray.origin.x - shadow_x, ray.origin.y - shadow_y);
                if dx * dx + dy * dy > reach * reach {
                    return false;
                }
                let object = &self.scene.objects[index];
                let (centre, radius) = object.bounds;
                may_hit(ray, centre, radius)
                    && object
                        .parts
                        .iter()
                        .any(|p| p.shape.intersect(ray).is_some())
            })
    }

    fn shade_object(
        &self,
        material: Material,
        normal: Vec3,
        light: Vec3,
        ambient: f32,
    ) -> [f32; 3] {
        let base = match material {
            Material::Solid(c) => c,
            Material::Football => football(normal),
        };
        let diffuse = ambient + (1.0 - ambient) * normal.dot(light).max(0.0);
        base.map(|c| c * diffuse)
    }

    fn ground(&self, point: Vec3, light: Vec3, sample_key: (u32, u32)) -> ([f32; 3], Semantic) {
        let look = &self.scene.look;
        let (x, y) = (point.x, point.y);
        let on_carpet = x.abs() <= CARPET_X && y.abs() <= CARPET_Y;
        let (mut colour, semantic) = if !on_carpet {
            let tile = 0.55 + 0.05 * unit_hash((x * 2.0) as i32 as u32, (y * 2.0) as i32 as u32, 7);
            ([tile, tile * 0.97, tile * 0.92], Semantic::Background)
        } else {
            let seed = look.texture_seed;
            let fibre = unit_hash(
                (x * 60.0).floor() as i32 as u32,
                (y * 60.0).floor() as i32 as u32,
                seed,
            ) - 0.5;
            let patch = value_noise(x, y, 0.7, seed ^ 0x55) - 0.5;
            let wear = value_noise(x, y, 2.3, seed ^ 0xAA);
            let is_line = self
                .markings
                .candidates(x, y)
                .iter()
                .any(|&i| self.scene.markings[i].covers(x, y));
            if is_line {
                let worn = 0.86 + 0.1 * value_noise(x, y, 0.15, seed ^ 0x33);
                ([worn, worn, worn * 0.97], Semantic::Line)
            } else {
                let t = look.carpet_tint;
                let brightness = 1.0 + 0.12 * fibre + 0.1 * patch + 0.12 * (wear - 0.5).max(0.0);
                (
                    [
                        0.17 * t[0] * brightness,
                        0.55 * t[1] * brightness,
                        0.2 * t[2] * brightness,
                    ],
                    Semantic::Field,
                )
            }
        };
        // Soft shadow: one jittered shadow ray to the light per sample.
        let jitter = Vec3::new(
            unit_hash(sample_key.0, sample_key.1, 1) - 0.5,
            unit_hash(sample_key.0, sample_key.1, 2) - 0.5,
            0.0,
        ) * 0.12;
        let to_light = (light + jitter).normalize();
        let shadow_ray = Ray {
            origin: point + Vec3::Z * 1e-3,
            direction: to_light,
        };
        let lit = if self.occluded(&shadow_ray) {
            0.0
        } else {
            to_light.z.max(0.0)
        };
        let light_level = look.ambient + (1.0 - look.ambient) * lit;
        for c in &mut colour {
            *c *= light_level;
        }
        (colour, semantic)
    }

    fn hall(&self, ray: &Ray) -> ([f32; 3], Semantic) {
        // Exit distance of the hall box (the origin is inside it).
        let exit = |o: f32, d: f32, bound: f32| {
            if d > 1e-9 {
                (bound - o) / d
            } else if d < -1e-9 {
                (-bound - o) / d
            } else {
                f32::INFINITY
            }
        };
        let (tx, ty) = (
            exit(ray.origin.x, ray.direction.x, HALL_X),
            exit(ray.origin.y, ray.direction.y, HALL_Y),
        );
        let tz = if ray.direction.z > 1e-9 {
            (HALL_Z - ray.origin.z) / ray.direction.z
        } else {
            f32::INFINITY
        };
        let t = tx.min(ty).min(tz);
        let p = ray.origin + ray.direction * t;
        if t == tz {
            return ([0.8, 0.8, 0.78], Semantic::Background);
        }
        let along = if t == tx { p.y } else { p.x };
        let wall = if t == tx { 1 } else { 2 };
        let banner = (0.7..1.6).contains(&p.z)
            && unit_hash((along / 2.0).floor() as i32 as u32, wall, 3) > 0.4;
        let colour = if banner {
            let h = hash((along / 2.0).floor() as i32 as u32, wall, 5);
            [
                (h & 255) as f32 / 255.0,
                ((h >> 8) & 255) as f32 / 255.0,
                ((h >> 16) & 255) as f32 / 255.0,
            ]
        } else {
            [0.62, 0.6, 0.58]
        };
        (colour, Semantic::Background)
    }

    fn trace(
        &self,
        ray: &Ray,
        candidates: &[usize],
        sample_key: (u32, u32),
        silhouettes: Option<&mut [u32]>,
    ) -> Surface {
        let look = &self.scene.look;
        let light = look.light_direction;
        let ground_t = if ray.direction.z < -1e-9 {
            -ray.origin.z / ray.direction.z
        } else {
            f32::INFINITY
        };
        if let Some((_t, index, normal, material)) =
            self.nearest_object(ray, candidates, ground_t, silhouettes)
        {
            let object: &Object = &self.scene.objects[index];
            return Surface {
                colour: self.shade_object(material, normal, light, look.ambient),
                semantic: object.semantic,
                object: Some(index),
            };
        }
        let hall_limit = ray.origin + ray.direction * ground_t;
        if ground_t.is_finite() && hall_limit.x.abs() <= HALL_X && hall_limit.y.abs() <= HALL_Y {
            let (colour, semantic) = self.ground(hall_limit, light, sample_key);
            return Surface {
                colour,
                semantic,
                object: None,
            };
        }
        let (colour, semantic) = self.hall(ray);
        Surface {
            colour,
            semantic,
            object: None,
        }
    }
}

/// White with black patches around the 12 directions of an icosahedron's vertices.
fn football(normal: Vec3) -> [f32; 3] {
    const PHI: f32 = 1.618_034;
    let vertices = [
        Vec3::new(0.0, 1.0, PHI),
        Vec3::new(0.0, -1.0, PHI),
        Vec3::new(0.0, 1.0, -PHI),
        Vec3::new(0.0, -1.0, -PHI),
        Vec3::new(1.0, PHI, 0.0),
        Vec3::new(-1.0, PHI, 0.0),
        Vec3::new(1.0, -PHI, 0.0),
        Vec3::new(-1.0, -PHI, 0.0),
        Vec3::new(PHI, 0.0, 1.0),
        Vec3::new(-PHI, 0.0, 1.0),
        Vec3::new(PHI, 0.0, -1.0),
        Vec3::new(-PHI, 0.0, -1.0),
    ];
    let scale = 1.0 / libm::sqrtf(1.0 + PHI * PHI);
    let patch = vertices.iter().any(|v| normal.dot(*v * scale) > 0.93);
    if patch {
        [0.06, 0.06, 0.07]
    } else {
        [0.93, 0.93, 0.92]
    }
}

/// Renders a scene seen by `geometry` (camera → robot ground frame) from a
/// robot standing at `robot` = (x, y, heading) on the field. `frame_seed`
/// makes the sensor noise. Rows are split over `threads`.
pub fn render(
    scene: &Scene,
    geometry: &CameraGeometry,
    robot: (f32, f32, f32),
    table: &RenderSetup,
    frame_seed: u32,
    threads: usize,
) -> Rendered {
    let camera_to_ground = geometry.pose().camera_to_ground();
    let robot_to_field = Mat3::from_rotation_z(robot.2);
    let rotation = robot_to_field * camera_to_ground.rotation();
    let origin = robot_to_field * camera_to_ground.translation() + Vec3::new(robot.0, robot.1, 0.0);
    let light = scene.look.light_direction;
    let shadows = (0..scene.objects.len())
        .map(|k| {
            let (centre, radius) = scene.objects[k].bounds;
            let elevation = light.z.max(0.2);
            let slide = centre.z / elevation;
            let reach = radius / elevation + (centre.z + radius) * 0.15 / elevation + 0.05;
            (
                k,
                centre.x - light.x * slide,
                centre.y - light.y * slide,
                reach,
            )
        })
        .collect();
    let tracer = Tracer {
        scene,
        markings: &table.markings,
        shadows,
    };
    let (width, height, s) = (table.width, table.height, table.supersample);
    let objects = scene.objects.len();
    let rows_per_thread = (height as usize).div_ceil(threads.max(1));
    let mut linear = vec![0f32; (width * height * 3) as usize];
    let mut semantic = vec![Semantic::Background as u8; (width * height) as usize];
    let mut visible_samples = vec![0u32; objects];
    let mut silhouette_samples = vec![0u32; objects];
    let mut visible_extent: Vec<Option<[f32; 4]>> = vec![None; objects];
    std::thread::scope(|scope| {
        let mut jobs = Vec::new();
        for (chunk, (colours, labels)) in linear
            .chunks_mut(rows_per_thread * width as usize * 3)
            .zip(semantic.chunks_mut(rows_per_thread * width as usize))
            .enumerate()
        {
            let tracer = &tracer;
            jobs.push(scope.spawn(move || {
                let mut visible = vec![0u32; objects];
                let mut silhouette = vec![0u32; objects];
                let mut extent: Vec<Option<[f32; 4]>> = vec![None; objects];
                let first_row = chunk * rows_per_thread;
                let last_row = (first_row + rows_per_thread).min(height as usize) as u32;
                let mut tiles: Vec<Vec<usize>> = Vec::new();
                for (row_in_chunk, (row_colours, row_labels)) in colours
                    .chunks_mut(width as usize * 3)
                    .zip(labels.chunks_mut(width as usize))
                    .enumerate()
                {
                    let v = (first_row + row_in_chunk) as u32;
                    if row_in_chunk == 0 || v.is_multiple_of(TILE) {
                        let band = v..(v - v % TILE + TILE).min(last_row);
                        tiles = (0..width.div_ceil(TILE))
                            .map(|t| {
                                let columns = t * TILE..((t + 1) * TILE).min(width);
                                tile_candidates(
                                    table,
                                    rotation,
                                    origin,
                                    &scene.objects,
                                    columns,
                                    band.clone(),
                                )
                            })
                            .collect();
                    }
                    for u in 0..width {
                        let candidates = &tiles[(u / TILE) as usize];
                        let mut sum = [0f32; 3];
                        let base = ((v * width + u) * s * s) as usize;
                        for j in 0..s {
                            for i in 0..s {
                                let sample = (j * s + i) as usize;
                                let key = (v * width + u, sample as u32);
                                let surface = match table.directions[base + sample] {
                                    Some(direction) => tracer.trace(
                                        &Ray {
                                            origin,
                                            direction: rotation * direction,
                                        },
                                        candidates,
                                        key,
                                        Some(&mut silhouette),
                                    ),
                                    None => Surface {
                                        colour: [0.0; 3],
                                        semantic: Semantic::Background,
                                        object: None,
                                    },
                                };
                                for (total, c) in sum.iter_mut().zip(surface.colour) {
                                    *total += c;
                                }
                                if let Some(index) = surface.object {
                                    visible[index] += 1;
                                    let (du, dv) = sample_offset(i, j, s);
                                    // COCO edges: centre coordinate + 0.5, ± half a sample.
                                    let half = 0.5 / s as f32;
                                    let (x, y) = (u as f32 + du + 0.5, v as f32 + dv + 0.5);
                                    let e = extent[index].get_or_insert([
                                        x - half,
                                        y - half,
                                        x + half,
                                        y + half,
                                    ]);
                                    *e = [
                                        e[0].min(x - half),
                                        e[1].min(y - half),
                                        e[2].max(x + half),
                                        e[3].max(y + half),
                                    ];
                                }
                                if i == s / 2 && j == s / 2 {
                                    row_labels[u as usize] = surface.semantic as u8;
                                }
                            }
                        }
                        let n = (s * s) as f32;
                        row_colours[u as usize * 3..u as usize * 3 + 3]
                            .copy_from_slice(&sum.map(|c| c / n));
                    }
                }
                (visible, silhouette, extent)
            }));
        }
        for job in jobs {
            let (visible, silhouette, extent) = job.join().expect("render thread");
            for index in 0..objects {
                visible_samples[index] += visible[index];
                silhouette_samples[index] += silhouette[index];
                visible_extent[index] = match (visible_extent[index], extent[index]) {
                    (Some(a), Some(b)) => Some([
                        a[0].min(b[0]),
                        a[1].min(b[1]),
                        a[2].max(b[2]),
                        a[3].max(b[3]),
                    ]),
                    (a, b) => a.or(b),
                };
            }
        }
    });
    let rgb = develop(&linear, width, height, &scene.look, frame_seed);
    Rendered {
        width,
        height,
        rgb,
        semantic,
        visible_samples,
        silhouette_samples,
        visible_extent,
    }
}

/// Side of the square pixel tiles whose rays are culled against objects together.
const TILE: u32 = 16;

/// The objects that any sample ray of the pixels `columns × rows` can meet:
/// the rays form a cone around their mean direction, and a bounding sphere
/// outside the cone (with a small margin) is dropped. Conservative, so the
/// image is the same as without culling.
fn tile_candidates(
    table: &RenderSetup,
    rotation: Mat3,
    origin: Vec3,
    objects: &[Object],
    columns: std::ops::Range<u32>,
    rows: std::ops::Range<u32>,
) -> Vec<usize> {
    let s = table.supersample;
    let mut rays = Vec::new();
    for v in rows {
        for u in columns.clone() {
            let base = ((v * table.width + u) * s * s) as usize;
            rays.extend(
                table.directions[base..base + (s * s) as usize]
                    .iter()
                    .flatten()
                    .copied(),
            );
        }
    }
    if rays.is_empty() {
        return Vec::new();
    }
    let axis = rays.iter().copied().sum::<Vec3>().normalize();
    let cos_spread = rays.iter().map(|r| r.dot(axis)).fold(1.0f32, f32::min);
    let spread = libm::acosf(cos_spread.clamp(-1.0, 1.0)) + 1e-3;
    let axis = rotation * axis;
    (0..objects.len())
        .filter(|&k| {
            let (centre, radius) = objects[k].bounds;
            let to_centre = centre - origin;
            let distance = to_centre.length();
            if distance <= radius {
                return true;
            }
            let angle = libm::acosf((to_centre.dot(axis) / distance).clamp(-1.0, 1.0));
            angle - libm::asinf(radius / distance) <= spread
        })
        .collect()
}

/// The sensor: a coarser sensor's blocks, defocus, motion blur, exposure and
/// white balance, vignetting, the tone curve, noise and chroma noise, 8 bits.
fn develop(
    linear: &[f32],
    width: u32,
    height: u32,
    look: &super::scene::Look,
    seed: u32,
) -> Vec<u8> {
    let (w, h) = (width as usize, height as usize);
    let mut image = linear.to_vec();
    if look.sensor_divisor > 1 {
        coarser_sensor(&mut image, w, h, look.sensor_divisor as usize);
    }
    if look.defocus_sigma_px > 0.0 {
        gaussian_blur(&mut image, w, h, look.defocus_sigma_px);
    }
    if look.motion_blur_px > 1 {
        let k = look.motion_blur_px as usize;
        for row in image.chunks_mut(w * 3) {
            let source = row.to_vec();
            for x in 0..w {
                let (lo, hi) = (x.saturating_sub(k / 2), (x + k / 2).min(w - 1));
                for c in 0..3 {
                    let sum: f32 = (lo..=hi).map(|i| source[i * 3 + c]).sum();
                    row[x * 3 + c] = sum / (hi - lo + 1) as f32;
                }
            }
        }
    }
    let (cx, cy) = ((w as f32 - 1.0) / 2.0, (h as f32 - 1.0) / 2.0);
    let corner2 = cx * cx + cy * cy;
    let mut out = vec![0u8; w * h * 3];
    for y in 0..h {
        for x in 0..w {
            let r2 = ((x as f32 - cx).powi(2) + (y as f32 - cy).powi(2)) / corner2;
            let gain = look.exposure * (1.0 - look.vignetting * r2);
            for c in 0..3 {
                let i = (y * w + x) * 3 + c;
                // Box–Muller from the pixel hash: the same noise for the same seed.
                let u1 = unit_hash(i as u32, seed, 11).max(1e-7);
                let u2 = unit_hash(i as u32, seed, 12);
                let noise =
                    libm::sqrtf(-2.0 * libm::logf(u1)) * libm::cosf(core::f32::consts::TAU * u2);
                let mut exposed = image[i] * look.white_balance[c] * gain;
                if look.gamma != 1.0 {
                    exposed = libm::powf(exposed.max(0.0), look.gamma);
                }
                let mut value = exposed * 255.0 + noise * look.noise_sigma;
                if look.chroma_noise > 0.0 {
                    let blotch = value_noise(x as f32, y as f32, 8.0, seed ^ (13 + c as u32));
                    value += (2.0 * blotch - 1.0) * look.chroma_noise;
                }
                out[i] = value.round().clamp(0.0, 255.0) as u8;
            }
        }
    }
    out
}

/// Averages the interleaved RGB image over `divisor × divisor` blocks and
/// interpolates it back (bilinear, block centres): a sensor that many times
/// coarser, upsampled to the frame's size.
fn coarser_sensor(image: &mut [f32], w: usize, h: usize, divisor: usize) {
    let (lw, lh) = (w.div_ceil(divisor), h.div_ceil(divisor));
    let mut low = vec![0.0f32; lw * lh * 3];
    let mut counts = vec![0.0f32; lw * lh];
    for y in 0..h {
        for x in 0..w {
            let j = (y / divisor) * lw + x / divisor;
            counts[j] += 1.0;
            for c in 0..3 {
                low[j * 3 + c] += image[(y * w + x) * 3 + c];
            }
        }
    }
    for (j, count) in counts.iter().enumerate() {
        for c in 0..3 {
            low[j * 3 + c] /= count;
        }
    }
    let d = divisor as f32;
    for y in 0..h {
        let gy = ((y as f32 + 0.5) / d - 0.5).clamp(0.0, (lh - 1) as f32);
        let (y0, fy) = (gy as usize, gy.fract());
        let y1 = (y0 + 1).min(lh - 1);
        for x in 0..w {
            let gx = ((x as f32 + 0.5) / d - 0.5).clamp(0.0, (lw - 1) as f32);
            let (x0, fx) = (gx as usize, gx.fract());
            let x1 = (x0 + 1).min(lw - 1);
            for c in 0..3 {
                let at = |xx: usize, yy: usize| low[(yy * lw + xx) * 3 + c];
                let top = at(x0, y0) + (at(x1, y0) - at(x0, y0)) * fx;
                let bottom = at(x0, y1) + (at(x1, y1) - at(x0, y1)) * fx;
                image[(y * w + x) * 3 + c] = top + (bottom - top) * fy;
            }
        }
    }
}

/// Separable Gaussian blur of the interleaved RGB image (σ in pixels, the
/// kernel cut at 3σ, edges clamped).
fn gaussian_blur(image: &mut [f32], w: usize, h: usize, sigma: f32) {
    let radius = libm::ceilf(3.0 * sigma) as usize;
    let weights: Vec<f32> = (0..=2 * radius)
        .map(|k| {
            let d = k as f32 - radius as f32;
            libm::expf(-d * d / (2.0 * sigma * sigma))
        })
        .collect();
    let total: f32 = weights.iter().sum();
    let weights: Vec<f32> = weights.iter().map(|v| v / total).collect();
    let pass = |image: &mut [f32], along_rows: bool| {
        let source = image.to_vec();
        let (outer, inner) = if along_rows { (h, w) } else { (w, h) };
        for o in 0..outer {
            for i in 0..inner {
                for c in 0..3 {
                    let mut sum = 0.0;
                    for (k, weight) in weights.iter().enumerate() {
                        let j = (i + k).saturating_sub(radius).min(inner - 1);
                        let (x, y) = if along_rows { (j, o) } else { (o, j) };
                        sum += weight * source[(y * w + x) * 3 + c];
                    }
                    let (x, y) = if along_rows { (i, o) } else { (o, i) };
                    image[(y * w + x) * 3 + c] = sum;
                }
            }
        }
    };
    pass(image, true);
    pass(image, false);
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ramp(w: usize, h: usize) -> Vec<f32> {
        (0..w * h * 3)
            .map(|i| ((i * 37) % 101) as f32 / 100.0)
            .collect()
    }

    #[test]
    fn blur_keeps_flat_images_and_the_mean() {
        let (w, h) = (23, 17);
        let mut flat = vec![0.4f32; w * h * 3];
        gaussian_blur(&mut flat, w, h, 1.3);
        assert!(flat.iter().all(|v| (v - 0.4).abs() < 1e-5));
        // Away from the edges (clamped), a blur keeps the local mean: one
        // bright pixel spreads into weights that sum to its value.
        let mut spike = vec![0.0f32; w * h * 3];
        spike[(8 * w + 11) * 3] = 1.0;
        gaussian_blur(&mut spike, w, h, 1.0);
        let sum: f32 = spike.iter().step_by(3).sum();
        assert!((sum - 1.0).abs() < 1e-4, "{sum}");
        assert!(spike[(8 * w + 11) * 3] < 0.2);
    }

    #[test]
    fn a_coarser_sensor_keeps_flat_images_and_block_means() {
        let (w, h) = (20, 12);
        let mut flat = vec![0.7f32; w * h * 3];
        coarser_sensor(&mut flat, w, h, 2);
        assert!(flat.iter().all(|v| (v - 0.7).abs() < 1e-6));
        // The result is smooth: no value outside the input's range, and a
        // 2×2 checkerboard becomes its mean.
        let mut checker: Vec<f32> = (0..w * h)
            .flat_map(|i| [((i % w + i / w) % 2) as f32; 3])
            .collect();
        coarser_sensor(&mut checker, w, h, 2);
        assert!(checker.iter().all(|v| (v - 0.5).abs() < 1e-6));
        let mut image = ramp(w, h);
        coarser_sensor(&mut image, w, h, 3);
        assert!(image.iter().all(|v| (0.0..=1.0).contains(v)));
    }
}
