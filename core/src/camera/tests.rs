//! Tests of the camera models: projection, undistortion and their
//! round trips, and the lenses other modules' tests share.

use super::*;

pub(crate) fn blackfly_intrinsics() -> Intrinsics {
    Intrinsics {
        fx: 700.0,
        fy: 700.0,
        cx: 719.5,
        cy: 543.5,
        width: 1440,
        height: 1088,
    }
}

pub(crate) fn wide_plumb_bob() -> CameraModel {
    let lens = Distortion::PlumbBob {
        k1: -0.28,
        k2: 0.07,
        p1: 4e-4,
        p2: -3e-4,
        k3: -0.004,
    };
    CameraModel::new(blackfly_intrinsics(), lens).unwrap()
}

pub(crate) fn fisheye() -> CameraModel {
    let lens = Distortion::Equidistant {
        k1: 0.05,
        k2: -0.01,
        k3: 0.002,
        k4: -0.0005,
    };
    CameraModel::new(
        Intrinsics {
            fx: 620.0,
            fy: 620.0,
            ..blackfly_intrinsics()
        },
        lens,
    )
    .unwrap()
}

fn finite_difference_jacobian(camera: &CameraModel, n: Vec2) -> Mat2 {
    let h = 1e-3;
    let dx = (camera.distort(n + Vec2::X * h).unwrap().0
        - camera.distort(n - Vec2::X * h).unwrap().0)
        / (2.0 * h);
    let dy = (camera.distort(n + Vec2::Y * h).unwrap().0
        - camera.distort(n - Vec2::Y * h).unwrap().0)
        / (2.0 * h);
    Mat2::from_cols(dx, dy)
}

#[test]
fn distortion_jacobian_matches_finite_differences() {
    for camera in [wide_plumb_bob(), fisheye()] {
        for &(x, y) in &[
            (0.0, 0.0),
            (0.3, -0.2),
            (-0.9, 0.6),
            (1.2, 0.8),
            (0.05, 1.1),
        ] {
            let n = Vec2::new(x, y);
            let analytic = camera.distort(n).unwrap().1;
            let numeric = finite_difference_jacobian(&camera, n);
            let error = (analytic - numeric).abs().to_cols_array();
            assert!(
                error.iter().all(|e| *e < 2e-3),
                "{:?} at {n}: {analytic} vs {numeric}",
                camera.distortion()
            );
        }
    }
}

#[test]
fn undistort_inverts_distort_over_the_image() {
    for camera in [wide_plumb_bob(), fisheye()] {
        for v in (0..1088).step_by(17) {
            for u in (0..1440).step_by(23) {
                let pixel = Point2::new(u as f32, v as f32);
                let n = camera.undistort(pixel).unwrap();
                let back = camera.pixel_from_distorted(camera.distort(n).unwrap().0);
                assert!(
                    (back.coords - pixel.coords).abs().max_element() < 2e-3,
                    "{pixel:?} -> {back:?}"
                );
            }
        }
    }
}

#[test]
fn points_past_the_lens_fold_are_refused() {
    // r·(1 - 0.4 r²) folds at r = 0.91: a point at 60° off-axis must not wrap in.
    let lens = Distortion::PlumbBob {
        k1: -0.4,
        k2: 0.0,
        p1: 0.0,
        p2: 0.0,
        k3: 0.0,
    };
    let camera = CameraModel::new(blackfly_intrinsics(), lens).unwrap();
    assert_eq!(
        camera.project(Point3::new(1.7, 0.0, 1.0)),
        Err(ProjectionError::OutsideLensDomain)
    );
    // The image corner lies beyond the largest distorted radius (0.61):
    // no ray reaches it.
    assert!(camera.undistort(Point2::new(0.0, 0.0)).is_err());
    assert!(camera.project(Point3::new(0.0, 0.0, -1.0)).is_err());
}

#[test]
fn bad_parameters_are_refused() {
    let good = blackfly_intrinsics();
    assert_eq!(
        CameraModel::new(
            Intrinsics {
                cx: f32::NAN,
                ..good
            },
            Distortion::None
        ),
        Err(CameraError::NonFiniteParameter)
    );
    assert_eq!(
        CameraModel::new(Intrinsics { width: 0, ..good }, Distortion::None),
        Err(CameraError::ZeroImageSize)
    );
    let lens = Distortion::Equidistant {
        k1: f32::INFINITY,
        k2: 0.0,
        k3: 0.0,
        k4: 0.0,
    };
    assert_eq!(
        CameraModel::new(good, lens),
        Err(CameraError::NonFiniteParameter)
    );
}
