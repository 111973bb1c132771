//! The camera model against OpenCV: `projectPoints`, `fisheye.projectPoints`,
//! `undistortPoints` and `fisheye.undistortPoints`, with values written once
//! by `fixtures/reference/make_opencv_reference.py`.

use pitchvision_core::{Camera, CameraGeometry, Ground, Pixel, Point2, Point3};
use pitchvision_testkit::{camera, fixture, pose_deg};
use serde::Deserialize;

#[derive(Deserialize)]
struct Reference {
    cameras: Vec<CameraBlock>,
}

#[derive(Deserialize)]
struct CameraBlock {
    camera: String,
    project: Projection,
    undistort: Undistortion,
    ground: Vec<GroundBlock>,
}

#[derive(Deserialize)]
struct Projection {
    points: Vec<[f64; 3]>,
    pixels: Vec<[f64; 2]>,
}

#[derive(Deserialize)]
struct Undistortion {
    pixels: Vec<[f64; 2]>,
    normalised: Vec<[f64; 2]>,
}

#[derive(Deserialize)]
struct GroundBlock {
    pose: PoseAngles,
    points: Vec<[f64; 3]>,
    pixels: Vec<[f64; 2]>,
}

#[derive(Deserialize)]
struct PoseAngles {
    height_m: f32,
    yaw_deg: f32,
    pitch_deg: f32,
    roll_deg: f32,
}

fn reference() -> Reference {
    let text = std::fs::read_to_string(fixture("reference/opencv_reference.json")).unwrap();
    serde_json::from_str(&text).unwrap()
}

/// f32 arithmetic on coordinates near 1440 px is good to about 1e-4 px.
const PIXEL_TOLERANCE: f64 = 5e-4;

#[test]
fn projection_matches_opencv() {
    for block in reference().cameras {
        let model = camera(&block.camera);
        for (point, expected) in block.project.points.iter().zip(&block.project.pixels) {
            let p: Point3<Camera> = Point3::new(point[0] as f32, point[1] as f32, point[2] as f32);
            let pixel = model.project(p).unwrap();
            let error = (pixel.x() as f64 - expected[0])
                .abs()
                .max((pixel.y() as f64 - expected[1]).abs());
            assert!(
                error < PIXEL_TOLERANCE,
                "{}: {point:?} -> {pixel:?}, OpenCV {expected:?}",
                block.camera
            );
        }
    }
}

#[test]
fn undistortion_matches_opencv() {
    for block in reference().cameras {
        let model = camera(&block.camera);
        let focal = model.intrinsics().fx as f64;
        assert!(block.undistort.pixels.len() > 90);
        for (pixel, expected) in block
            .undistort
            .pixels
            .iter()
            .zip(&block.undistort.normalised)
        {
            let p: Point2<Pixel> = Point2::new(pixel[0] as f32, pixel[1] as f32);
            let n = model.undistort(p).unwrap();
            // Compare in pixels of the ideal image, relative to the ray's length
            // (f32 keeps 24 bits of |n|, which reaches 5 at a fisheye's corner).
            let length = (expected[0].hypot(expected[1])).max(1.0);
            let error = focal
                * (n.x as f64 - expected[0])
                    .abs()
                    .max((n.y as f64 - expected[1]).abs())
                / length;
            assert!(
                error < 2e-3,
                "{}: {pixel:?} -> {n}, OpenCV {expected:?}",
                block.camera
            );
        }
    }
}

#[test]
fn ground_projection_matches_opencv_with_the_documented_pose() {
    for block in reference().cameras {
        let model = camera(&block.camera);
        for ground in &block.ground {
            let pose = &ground.pose;
            let geometry = CameraGeometry::new(
                model,
                pose_deg(pose.height_m, pose.yaw_deg, pose.pitch_deg, pose.roll_deg),
            );
            for (point, expected) in ground.points.iter().zip(&ground.pixels) {
                let g: Point3<Ground> =
                    Point3::new(point[0] as f32, point[1] as f32, point[2] as f32);
                let pixel = geometry.ground_to_pixel(g).unwrap();
                let error = (pixel.x() as f64 - expected[0])
                    .abs()
                    .max((pixel.y() as f64 - expected[1]).abs());
                assert!(
                    error < PIXEL_TOLERANCE,
                    "{}: {point:?} -> {pixel:?}, OpenCV {expected:?}",
                    block.camera
                );
                // And back: the pixel OpenCV computed sees the same field point.
                let seen = geometry
                    .pixel_to_ground(Point2::new(expected[0] as f32, expected[1] as f32))
                    .unwrap();
                let distance = (seen.coords - g.coords).length();
                let range = g.coords.truncate().length().max(0.5);
                assert!(
                    distance < 1e-3 * range,
                    "{}: {point:?} seen at {seen:?}",
                    block.camera
                );
            }
        }
    }
}
