//! After the boundary scan: shadow points, and the obstacles as objects.
//!
//! A cluster's lowest pixel in a column is its ground contact only where the
//! object stands on the field there. Where a part overhangs the carpet (an
//! arm, the top of a body that looks wider under a pitched-down camera, a
//! part hidden behind a nearer one) the lowest pixel lies on the part, above
//! the ground, and projects behind the object. Along a cluster's points in
//! column order such a part starts with a *jump up*: the foot rises by more
//! than [`SHADOW_JUMP_PX`] from one scanned column to the next and projects
//! more than [`SHADOW_BEHIND_M`] farther, where a real ground contact line
//! stays continuous. From the jump on, points are
//! shadows until the foot comes back down to the level before the jump (the
//! carpet line resumes) or the cluster skips a column. The walk runs both
//! ways, so an overhang on either side is found; a point is a shadow if
//! either walk says so.
//!
//! A tall body that looks wider at the top under a pitched-down camera has
//! no jump: beyond its ground corner the lowest pixels follow the image of
//! its vertical edge. A vertical line projects onto the ground along the
//! ray from the camera, so a point whose ground point lies radially behind
//! its neighbour's (within [`SHADOW_RADIAL_TAN`] of the ray), at the end of
//! a run of such steps over which the foot rose [`SHADOW_EDGE_RISE_PX`] or
//! more, is a shadow too; a face of the object runs at an angle to the ray,
//! or the camera would see it edge-on. The rise is counted in pixels, not
//! metres: under a steep camera an edge's image climbs a pixel or two a
//! column while its ground points move only a centimetre or two, and at
//! range one row of jitter on a face's foot moves its ground point
//! decimetres.
//!
//! Shadow points stay in `points` (flagged) and in the free-space summary,
//! as the limit of what is seen to be free: the ground up to them is seen.
//! They are left out of an object's nearest point and width.

use crate::coords::{Ground, Point2};
use crate::obstacle::{ObstacleConfig, ObstaclePoint, Obstacles};

/// Rise of the foot row between adjacent scanned columns of one cluster,
/// pixels, beyond which the higher column may start a shadow.
pub const SHADOW_JUMP_PX: f32 = 8.0;

/// How much farther than its neighbour a point must project to start a
/// shadow, metres: an overhang projects decimetres to metres behind the
/// object, while a dark patch of carpet at the base of an object shifts the
/// foot by a few centimetres.
pub const SHADOW_BEHIND_M: f32 = 0.15;

/// Least rise of the foot, pixels, over a run of radial steps (each point
/// radially behind its neighbour) that makes the points after it points of
/// a vertical edge: a foot line's pixel jitter is a row, and it goes down
/// as often as up.
pub const SHADOW_EDGE_RISE_PX: f32 = 2.0;

/// Largest lateral-to-radial ratio of a radial step (tan 11°): a vertical
/// edge projects onto the ground along the ray from the camera, a face of
/// the object at an angle to it.
pub const SHADOW_RADIAL_TAN: f32 = 0.2;

/// Objects kept per frame; more are counted in
/// [`Obstacles::dropped_objects`].
pub const MAX_OBJECTS: usize = 32;

/// One obstacle: a run of one cluster's points in adjacent scanned columns,
/// with at least one point that is not a shadow.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ObstacleObject {
    /// The cluster's number.
    pub cluster: u16,
    /// Its nearest ground point (of its points that are not shadows).
    pub nearest: Point2<Ground>,
    /// Distance of `nearest`, metres.
    pub nearest_m: f32,
    /// Smallest and largest bearing of all its points, radians.
    pub bearing_rad: (f32, f32),
    /// Extent across the bearing of `nearest` of its points that are not
    /// shadows, metres.
    pub width_m: f32,
    /// Its points, shadows included.
    pub points: u16,
    /// Of those, shadows.
    pub shadow_points: u16,
}

const NONE: u16 = u16::MAX;

/// Flags the shadow points of `out` and fills `out.objects`. `seen` is
/// scratch with an entry per cluster number (the boundary scan's).
pub(crate) fn find_objects<const N: usize, const K: usize>(
    config: &ObstacleConfig,
    seen: &mut [u16],
    out: &mut Obstacles<N, K>,
) {
    let count = out.points.len();
    // Each point's neighbours of the same cluster in column order.
    let mut previous = [NONE; N];
    let mut next = [NONE; N];
    seen.fill(NONE);
    for (i, point) in out.points.iter().enumerate() {
        if let Some(last) = seen.get_mut(point.cluster as usize) {
            previous[i] = *last;
            *last = i as u16;
        }
    }
    seen.fill(NONE);
    for (i, point) in out.points.iter().enumerate().rev() {
        if let Some(last) = seen.get_mut(point.cluster as usize) {
            next[i] = *last;
            *last = i as u16;
        }
    }
    let step = config.column_step.max(1) as f32;
    walk(0..count, &previous, step, out);
    walk((0..count).rev(), &next, step, out);

    // One object per run of a cluster's points in adjacent scanned columns
    // (a cluster that reaches the background joins several bodies; the
    // columns between them, whose feet lie out of range, split them again).
    let adjacent = |a: usize, b: usize| {
        let (Some(a), Some(b)) = (out.points.get(a), out.points.get(b)) else {
            return false;
        };
        (a.pixel.x() - b.pixel.x()).abs() <= step
    };
    let starts_run = |i: usize| previous[i] == NONE || !adjacent(previous[i] as usize, i);
    for start in (0..count).filter(|&i| starts_run(i)) {
        let chain = || run(start, &next, &adjacent);
        let points = &out.points;
        let Some(nearest) = chain()
            .filter_map(|i| points.get(i))
            .filter(|p| !p.shadow)
            .min_by(|a, b| a.distance_m.total_cmp(&b.distance_m))
            .copied()
        else {
            continue;
        };
        let (sin, cos) = (
            libm::sinf(nearest.bearing_rad),
            libm::cosf(nearest.bearing_rad),
        );
        let across = |p: &ObstaclePoint| -sin * p.ground.x() + cos * p.ground.y();
        let mut object = ObstacleObject {
            cluster: nearest.cluster,
            nearest: nearest.ground,
            nearest_m: nearest.distance_m,
            bearing_rad: (f32::INFINITY, f32::NEG_INFINITY),
            width_m: 0.0,
            points: 0,
            shadow_points: 0,
        };
        let (mut left, mut right) = (f32::INFINITY, f32::NEG_INFINITY);
        for point in chain().filter_map(|i| points.get(i)) {
            object.points = object.points.saturating_add(1);
            object.bearing_rad.0 = object.bearing_rad.0.min(point.bearing_rad);
            object.bearing_rad.1 = object.bearing_rad.1.max(point.bearing_rad);
            if point.shadow {
                object.shadow_points = object.shadow_points.saturating_add(1);
            } else {
                left = left.min(across(point));
                right = right.max(across(point));
            }
        }
        object.width_m = right - left;
        if out.objects.push(object).is_err() {
            out.dropped_objects += 1;
        }
    }
}

/// The indices of a run of a cluster's points from `start` along `next`,
/// while `adjacent(this, next)`.
fn run<'a, const N: usize>(
    start: usize,
    next: &'a [u16; N],
    adjacent: impl Fn(usize, usize) -> bool + 'a,
) -> impl Iterator<Item = usize> + 'a {
    let mut i = Some(start);
    core::iter::from_fn(move || {
        let here = i?;
        i = next
            .get(here)
            .map(|&n| n as usize)
            .filter(|&n| n != NONE as usize && adjacent(here, n));
        Some(here)
    })
}

/// One direction of the shadow walk: each point in `order` against its
/// neighbour `link[i]` of the same cluster (the one before it in that
/// direction). `ground` is the foot row before the jump that started the
/// current shadow, NaN on the ground.
fn walk<const N: usize, const K: usize>(
    order: impl Iterator<Item = usize>,
    link: &[u16; N],
    step: f32,
    out: &mut Obstacles<N, K>,
) {
    let mut ground = [f32::NAN; N];
    // The foot's rise over the run of radial steps ending at each point,
    // half pixels (saturating: a byte a point on the co-processor's stack).
    let mut rise_half_px = [0u8; N];
    for i in order {
        let (Some(&neighbour), Some(point)) = (link.get(i), out.points.get(i).copied()) else {
            continue;
        };
        let (here, here_m) = (point.pixel, point.distance_m);
        let before = out
            .points
            .get(neighbour as usize)
            .map(|p| (p.pixel, p.distance_m));
        let reference = ground.get(neighbour as usize).copied().unwrap_or(f32::NAN);
        let row = match before.filter(|(b, _)| (here.x() - b.x()).abs() <= step) {
            None => f32::NAN,
            Some((before, before_m)) if reference.is_nan() => {
                if here.y() < before.y() - SHADOW_JUMP_PX && here_m > before_m + SHADOW_BEHIND_M {
                    before.y()
                } else {
                    f32::NAN
                }
            }
            Some(_) if here.y() >= reference - SHADOW_JUMP_PX => f32::NAN,
            Some(_) => reference,
        };
        // On the image of a vertical edge: the ground point runs radially
        // away from the neighbour's, and the foot has risen along such steps.
        let radial_rise = before
            .filter(|(b, _)| (here.x() - b.x()).abs() <= step)
            .and_then(|_| out.points.get(neighbour as usize))
            .filter(|b| {
                let (sin, cos) = (libm::sinf(b.bearing_rad), libm::cosf(b.bearing_rad));
                let h = point.ground;
                let (dx, dy) = (h.x() - b.ground.x(), h.y() - b.ground.y());
                let radial = cos * dx + sin * dy;
                let lateral = libm::fabsf(-sin * dx + cos * dy);
                radial > 0.0 && lateral < SHADOW_RADIAL_TAN * radial
            })
            .map(|b| {
                let before_px = rise_half_px
                    .get(neighbour as usize)
                    .map_or(0.0, |&r| f32::from(r) / 2.0);
                b.pixel.y() - here.y() + before_px
            });
        let vertical_edge = radial_rise.is_some_and(|rise_px| rise_px >= SHADOW_EDGE_RISE_PX);
        if let Some(slot) = rise_half_px.get_mut(i) {
            // `as` saturates: a fall is 0, a climb past 127 px stays 127.
            *slot = (radial_rise.unwrap_or(0.0) * 2.0) as u8;
        }
        if let (Some(slot), Some(point)) = (ground.get_mut(i), out.points.get_mut(i)) {
            *slot = row;
            point.shadow |= !row.is_nan() || vertical_edge;
        }
    }
}

#[cfg(test)]
mod tests {
    use std::vec::Vec;

    use super::*;
    use crate::coords::Pixel;
    use crate::obstacle::ObstaclePoint;

    /// Points of one cluster, `(column, foot row, ground x, ground y)`.
    fn points(spec: &[(f32, f32, f32, f32)]) -> Obstacles<64, 8> {
        let mut out = Obstacles::<64, 8>::new();
        for &(x, v, gx, gy) in spec {
            let ground = Point2::<Ground>::new(gx, gy);
            let polar = ground.polar();
            out.points
                .push(ObstaclePoint {
                    pixel: Point2::<Pixel>::new(x, v),
                    ground,
                    distance_m: polar.distance_m,
                    bearing_rad: polar.bearing_rad,
                    cluster: 1,
                    shadow: false,
                })
                .unwrap();
        }
        out
    }

    fn shadows(spec: &[(f32, f32, f32, f32)]) -> (Vec<bool>, Obstacles<64, 8>) {
        let mut out = points(spec);
        find_objects(&ObstacleConfig::default(), &mut [0u16; 4], &mut out);
        (out.points.iter().map(|p| p.shadow).collect(), out)
    }

    /// A body's foot (row 100 − column) on a face across the ray 1 m ahead,
    /// and arms (rows 60–62) that project 0.6 m behind it.
    fn body_and_arms() -> Vec<(f32, f32, f32, f32)> {
        let arm = |x: f32, v: f32| (x, v, 1.6, x * 0.02);
        let body = |x: f32| (x, 102.0 - x, 1.0, x * 0.02);
        [
            arm(0.0, 61.0),
            arm(1.0, 60.0),
            body(2.0),
            body(3.0),
            body(4.0),
            body(5.0),
            arm(6.0, 62.0),
            arm(7.0, 61.0),
            arm(8.0, 60.0),
        ]
        .to_vec()
    }

    #[test]
    fn an_overhang_on_either_side_is_a_shadow() {
        let (flags, out) = shadows(&body_and_arms());
        assert_eq!(
            flags,
            [true, true, false, false, false, false, true, true, true]
        );
        assert_eq!(out.objects.len(), 1);
        let object = out.objects[0];
        assert_eq!((object.points, object.shadow_points), (9, 5));
        // Nearest: the body's first column, not an arm; width: the body's
        // four columns, 0.02 m apart across the ray.
        assert!((object.nearest_m - 1.0f32.hypot(0.04)).abs() < 1e-6);
        assert!((object.width_m - 0.06).abs() < 1e-3, "{}", object.width_m);
    }

    #[test]
    fn a_face_at_an_angle_is_no_shadow_and_a_vertical_edge_is() {
        // A face running across the ray, its feet rising 3 rows a column.
        let face: Vec<_> = (0..6)
            .map(|x| {
                (
                    x as f32,
                    100.0 - 3.0 * x as f32,
                    1.0 + 0.02 * x as f32,
                    0.05 * x as f32,
                )
            })
            .collect();
        let (flags, _) = shadows(&face);
        assert!(flags.iter().all(|s| !s), "{flags:?}");
        // The image of a vertical edge: ground points 0.1 m apart along the
        // ray at bearing 0.2 rad.
        let along_ray = |x: f32, v: f32, m: f32| (x, v, m * 0.2f32.cos(), m * 0.2f32.sin());
        let edge: Vec<_> = (0..4)
            .map(|x| along_ray(x as f32, 100.0 - 5.0 * x as f32, 1.0 + 0.1 * x as f32))
            .collect();
        let (flags, _) = shadows(&edge);
        assert_eq!(flags, [false, true, true, true]);
    }

    #[test]
    fn a_slowly_climbing_edge_is_flagged_once_it_has_risen_and_jitter_is_not() {
        // Under a steep camera, off to the side: an edge's image climbs a
        // pixel a column while its ground points move 1 cm along the ray.
        let along_ray = |x: f32, v: f32, m: f32| (x, v, m * 0.5f32.cos(), m * 0.5f32.sin());
        let edge: Vec<_> = (0..5)
            .map(|x| along_ray(x as f32, 200.0 - x as f32, 0.6 + 0.01 * x as f32))
            .collect();
        let (flags, _) = shadows(&edge);
        assert_eq!(flags, [false, false, true, true, true]);
        // A foot line far away whose row jitters by one: one row moves the
        // ground point decimetres along the ray, and it goes down again.
        let rows = [100.0, 99.0, 100.0, 99.0, 100.0, 99.0];
        let line: Vec<_> = rows
            .iter()
            .enumerate()
            .map(|(x, &v)| along_ray(x as f32, v, if v < 100.0 { 3.2 } else { 3.0 }))
            .collect();
        let (flags, _) = shadows(&line);
        assert!(flags.iter().all(|s| !s), "{flags:?}");
    }

    #[test]
    fn a_shadow_ends_where_the_carpet_line_resumes() {
        // A hand held out between two feet: up, then back down to the feet.
        let foot = |x: f32, v: f32| (x, v, 1.0, 0.03 * x);
        let hand = |x: f32| (x, 70.0, 1.8, 0.03 * x);
        let (flags, _) = shadows(&[
            foot(0.0, 100.0),
            foot(1.0, 100.0),
            hand(2.0),
            hand(3.0),
            foot(4.0, 99.0),
            foot(5.0, 100.0),
        ]);
        assert_eq!(flags, [false, false, true, true, false, false]);
    }

    #[test]
    fn a_gap_of_columns_splits_a_cluster_into_objects() {
        let foot = |x: f32| (x, 100.0, 1.0, 0.03 * x);
        let (_, out) = shadows(&[foot(0.0), foot(1.0), foot(5.0), foot(6.0), foot(7.0)]);
        let sizes: Vec<u16> = out.objects.iter().map(|o| o.points).collect();
        assert_eq!(sizes, [2, 3]);
    }

    #[test]
    fn objects_overflow_is_counted() {
        let mut out = Obstacles::<64, 8>::new();
        for cluster in 0..(MAX_OBJECTS as u16 + 3) {
            let ground = Point2::<Ground>::new(1.0, 0.0);
            out.points
                .push(ObstaclePoint {
                    pixel: Point2::<Pixel>::new(cluster as f32 * 10.0, 100.0),
                    ground,
                    distance_m: 1.0,
                    bearing_rad: 0.0,
                    cluster: cluster + 1,
                    shadow: false,
                })
                .unwrap();
        }
        find_objects(&ObstacleConfig::default(), &mut [0u16; 64], &mut out);
        assert_eq!(out.objects.len(), MAX_OBJECTS);
        assert_eq!(out.dropped_objects, 3);
    }
}
