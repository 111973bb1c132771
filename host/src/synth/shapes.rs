//! Ray intersection with the renderer's primitives, in the field frame
//! (metres, z up): spheres, capsules (limbs, posts, the crossbar) and
//! oriented boxes (bodies).

use glam::{Mat3, Vec3};

/// A ray `origin + t · direction`, `direction` of unit length.
#[derive(Clone, Copy, Debug)]
pub struct Ray {
    /// Start.
    pub origin: Vec3,
    /// Unit direction.
    pub direction: Vec3,
}

/// A solid primitive.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Shape {
    /// Centre and radius.
    Sphere { centre: Vec3, radius: f32 },
    /// The points within `radius` of the segment `a`–`b`.
    Capsule { a: Vec3, b: Vec3, radius: f32 },
    /// A box of half extents `half` around `centre`, axes the columns of `axes`.
    Cuboid {
        centre: Vec3,
        axes: Mat3,
        half: Vec3,
    },
}

/// A hit: ray parameter and outward unit normal.
#[derive(Clone, Copy, Debug)]
pub struct Hit {
    /// Distance along the ray.
    pub t: f32,
    /// Outward surface normal.
    pub normal: Vec3,
}

impl Shape {
    /// A sphere that contains the shape.
    pub fn bounding_sphere(&self) -> (Vec3, f32) {
        match *self {
            Self::Sphere { centre, radius } => (centre, radius),
            Self::Capsule { a, b, radius } => ((a + b) * 0.5, (b - a).length() * 0.5 + radius),
            Self::Cuboid { centre, half, .. } => (centre, half.length()),
        }
    }

    /// The first hit with `t > 0`, if any.
    pub fn intersect(&self, ray: &Ray) -> Option<Hit> {
        match *self {
            Self::Sphere { centre, radius } => sphere(ray, centre, radius),
            Self::Capsule { a, b, radius } => capsule(ray, a, b, radius),
            Self::Cuboid { centre, axes, half } => cuboid(ray, centre, axes, half),
        }
    }

    /// Points on the surface (for tests and 3D extents): the extreme points
    /// along many directions.
    pub fn support(&self, direction: Vec3) -> Vec3 {
        let d = direction.normalize_or_zero();
        match *self {
            Self::Sphere { centre, radius } => centre + d * radius,
            Self::Capsule { a, b, radius } => {
                let end = if (b - a).dot(d) > 0.0 { b } else { a };
                end + d * radius
            }
            Self::Cuboid { centre, axes, half } => {
                let local = axes.transpose() * d;
                centre
                    + axes
                        * Vec3::new(
                            half.x * local.x.signum(),
                            half.y * local.y.signum(),
                            half.z * local.z.signum(),
                        )
            }
        }
    }
}

/// Whether a ray can hit a sphere of this centre and radius at all.
pub fn may_hit(ray: &Ray, centre: Vec3, radius: f32) -> bool {
    let to_centre = centre - ray.origin;
    let along = to_centre.dot(ray.direction);
    let closest2 = to_centre.length_squared() - along * along;
    closest2 <= radius * radius && (along > 0.0 || to_centre.length_squared() <= radius * radius)
}

fn sphere(ray: &Ray, centre: Vec3, radius: f32) -> Option<Hit> {
    let oc = ray.origin - centre;
    let b = oc.dot(ray.direction);
    let c = oc.length_squared() - radius * radius;
    let discriminant = b * b - c;
    if discriminant < 0.0 {
        return None;
    }
    let root = libm::sqrtf(discriminant);
    let t = if -b - root > 1e-5 {
        -b - root
    } else {
        -b + root
    };
    (t > 1e-5).then(|| Hit {
        t,
        normal: (ray.origin + ray.direction * t - centre) / radius,
    })
}

/// Ray–capsule intersection (after Iñigo Quílez's formulation).
fn capsule(ray: &Ray, a: Vec3, b: Vec3, radius: f32) -> Option<Hit> {
    let ba = b - a;
    let oa = ray.origin - a;
    let baba = ba.dot(ba);
    let bard = ba.dot(ray.direction);
    let baoa = ba.dot(oa);
    let rdoa = ray.direction.dot(oa);
    let oaoa = oa.dot(oa);
    let qa = baba - bard * bard;
    let qb = baba * rdoa - baoa * bard;
    let qc = baba * oaoa - baoa * baoa - radius * radius * baba;
    let h = qb * qb - qa * qc;
    if h >= 0.0 && qa.abs() > 1e-12 {
        let t = (-qb - libm::sqrtf(h)) / qa;
        let y = baoa + t * bard;
        if y > 0.0 && y < baba && t > 1e-5 {
            let point = ray.origin + ray.direction * t;
            let axis_point = a + ba * (y / baba);
            return Some(Hit {
                t,
                normal: (point - axis_point) / radius,
            });
        }
    }
    // The caps: sphere hits beyond either end of the segment.
    [sphere(ray, a, radius), sphere(ray, b, radius)]
        .into_iter()
        .flatten()
        .filter(|hit| {
            let y = (ray.origin + ray.direction * hit.t - a).dot(ba);
            y <= 0.0 || y >= baba
        })
        .min_by(|x, y| x.t.total_cmp(&y.t))
}

fn cuboid(ray: &Ray, centre: Vec3, axes: Mat3, half: Vec3) -> Option<Hit> {
    let to_local = axes.transpose();
    let origin = to_local * (ray.origin - centre);
    let direction = to_local * ray.direction;
    let (mut near, mut far) = (f32::NEG_INFINITY, f32::INFINITY);
    let mut near_axis = 0;
    let mut near_sign = 1.0;
    for axis in 0..3 {
        let (o, d, h) = (origin[axis], direction[axis], half[axis]);
        if d.abs() < 1e-12 {
            if o.abs() > h {
                return None;
            }
            continue;
        }
        let (t1, t2) = ((-h - o) / d, (h - o) / d);
        let (low, high, sign) = if t1 < t2 {
            (t1, t2, -1.0)
        } else {
            (t2, t1, 1.0)
        };
        if low > near {
            near = low;
            near_axis = axis;
            near_sign = sign;
        }
        far = far.min(high);
    }
    if near > far || far < 1e-5 || near < 1e-5 {
        return None;
    }
    let mut local_normal = Vec3::ZERO;
    local_normal[near_axis] = near_sign;
    Some(Hit {
        t: near,
        normal: axes * local_normal,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ray(origin: Vec3, target: Vec3) -> Ray {
        Ray {
            origin,
            direction: (target - origin).normalize(),
        }
    }

    #[test]
    fn analytic_hits() {
        let r = ray(Vec3::new(-5.0, 0.0, 0.0), Vec3::ZERO);
        let sphere = Shape::Sphere {
            centre: Vec3::ZERO,
            radius: 1.0,
        };
        assert!((sphere.intersect(&r).unwrap().t - 4.0).abs() < 1e-5);
        let capsule = Shape::Capsule {
            a: Vec3::new(0.0, 0.0, -1.0),
            b: Vec3::new(0.0, 0.0, 1.0),
            radius: 0.5,
        };
        let hit = capsule.intersect(&r).unwrap();
        assert!((hit.t - 4.5).abs() < 1e-5 && (hit.normal - Vec3::NEG_X).length() < 1e-5);
        // Over the top: the cap.
        let top = ray(Vec3::new(0.0, 0.0, 5.0), Vec3::ZERO);
        assert!((capsule.intersect(&top).unwrap().t - 3.5).abs() < 1e-5);
        let cube = Shape::Cuboid {
            centre: Vec3::ZERO,
            axes: Mat3::IDENTITY,
            half: Vec3::splat(1.0),
        };
        let hit = cube.intersect(&r).unwrap();
        assert!((hit.t - 4.0).abs() < 1e-5 && (hit.normal - Vec3::NEG_X).length() < 1e-5);
        let turned = Shape::Cuboid {
            centre: Vec3::ZERO,
            axes: Mat3::from_rotation_z(core::f32::consts::FRAC_PI_4),
            half: Vec3::splat(1.0),
        };
        assert!((turned.intersect(&r).unwrap().t - (5.0 - 2f32.sqrt())).abs() < 1e-4);
        let miss = ray(Vec3::new(-5.0, 3.0, 0.0), Vec3::new(0.0, 3.0, 0.0));
        assert!(
            sphere.intersect(&miss).is_none()
                && cube.intersect(&miss).is_none()
                && capsule.intersect(&miss).is_none()
        );
    }
}
