//! One frame's results as the league's messages.
//!
//! - **Obstacles** (the classical detector): one `soccer_vision_3d_msgs/Obstacle`
//!   per obstacle object of the frame's JSON line. `bb.center` is the
//!   object's nearest ground point (`nearest_m`, z = 0), turned by its
//!   bearing so that the box's y axis lies across the line of sight;
//!   `bb.size.y` is its width across that bearing (`width_m`); depth and
//!   height are not measured (0). Confidence: unknown (−1), the method has
//!   none.
//! - **Detections** (the RGB-S or RGB network), by class name:
//!   - `ball`: 3-D `Ball` at its ground position, centre at the ball's
//!     radius above the field (where the detector placed it);
//!   - `goalpost` and `robot`: 3-D `Goalpost` / `Robot` with `bb.center` at
//!     the box's foot point on the ground, turned by its bearing, size not
//!     measured (0);
//!   - the confidence is the detection's score; attributes are unknown (0).
//!   - A detection above the horizon has no ground point: it is in the 2-D
//!     arrays only. Other class names are not published.
//! - **2-D**: each detection's box in pixels, in ROS image coordinates (the
//!   centre of the top-left pixel is (0, 0), so a centre is the JSON box's
//!   edge-coordinate centre − 0.5); `size_x`, `size_y` its width and height.

use super::msgs::{
    vision_2d, vision_3d, BoundingBox2D, BoundingBox3D, Confidence, GoalpostAttributes, Header,
    Point, Point2D, Pose, Pose2D, Quaternion, RobotAttributes, Time, Vector3,
};
use crate::detector::Detection;
use crate::report::ObstaclesJson;

/// The frames the messages are in.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct FrameIds {
    /// The robot's ground frame of the 3-D messages (x forward, y left, z
    /// up, on the field under the robot): the frame of the pose's
    /// `camera_to_ground`.
    pub ground: String,
    /// The camera's optical frame of the 2-D messages.
    pub camera: String,
}

impl Default for FrameIds {
    fn default() -> Self {
        Self {
            ground: "base_footprint".into(),
            camera: "camera_optical_frame".into(),
        }
    }
}

/// The detector's arrays of one frame.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct DetectorMessages {
    /// Balls on the ground.
    pub balls: vision_3d::BallArray,
    /// Goal posts on the ground.
    pub goalposts: vision_3d::GoalpostArray,
    /// Robots on the ground.
    pub robots: vision_3d::RobotArray,
    /// Balls in the image.
    pub balls_2d: vision_2d::BallArray,
    /// Goal posts in the image.
    pub goalposts_2d: vision_2d::GoalpostArray,
    /// Robots in the image.
    pub robots_2d: vision_2d::RobotArray,
}

/// Every message of one frame.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct FrameMessages {
    /// The classical detector's obstacles, every frame.
    pub obstacles: vision_3d::ObstacleArray,
    /// The network's detections, on frames it ran on.
    pub detector: Option<DetectorMessages>,
}

/// The messages of a frame captured at `timestamp_s` with these results;
/// `ball_radius_m` is the detector's.
pub fn frame_messages(
    timestamp_s: f64,
    frames: &FrameIds,
    obstacles: &ObstaclesJson,
    detections: Option<&[Detection]>,
    ball_radius_m: f32,
) -> FrameMessages {
    let stamp = Time::from_seconds(timestamp_s);
    let ground = Header {
        stamp,
        frame_id: frames.ground.clone(),
    };
    let camera = Header {
        stamp,
        frame_id: frames.camera.clone(),
    };
    let obstacles = vision_3d::ObstacleArray {
        header: ground.clone(),
        obstacles: obstacles
            .objects
            .iter()
            .map(|object| {
                let [x, y] = object.nearest_m;
                vision_3d::Obstacle {
                    bb: ground_box(
                        x,
                        y,
                        Vector3 {
                            x: 0.0,
                            y: object.width_m as f64,
                            z: 0.0,
                        },
                    ),
                    confidence: Confidence {
                        confidence: Confidence::UNKNOWN,
                    },
                }
            })
            .collect(),
    };
    let detector = detections.map(|detections| {
        let mut messages = DetectorMessages::default();
        for header in [
            &mut messages.balls.header,
            &mut messages.goalposts.header,
            &mut messages.robots.header,
        ] {
            *header = ground.clone();
        }
        for header in [
            &mut messages.balls_2d.header,
            &mut messages.goalposts_2d.header,
            &mut messages.robots_2d.header,
        ] {
            *header = camera.clone();
        }
        for detection in detections {
            add_detection(&mut messages, detection, ball_radius_m);
        }
        messages
    });
    FrameMessages {
        obstacles,
        detector,
    }
}

fn add_detection(messages: &mut DetectorMessages, detection: &Detection, ball_radius_m: f32) {
    let confidence = Confidence {
        confidence: detection.score,
    };
    let [x0, y0, x1, y1] = detection.bbox.map(f64::from);
    let centre = Point2D {
        x: (x0 + x1) / 2.0 - 0.5,
        y: (y0 + y1) / 2.0 - 0.5,
    };
    let image_box = BoundingBox2D {
        center: Pose2D {
            position: centre,
            theta: 0.0,
        },
        size_x: x1 - x0,
        size_y: y1 - y0,
    };
    let on_ground = detection
        .ground_m
        .map(|[x, y]| ground_box(x, y, Vector3::default()));
    match detection.class.as_str() {
        "ball" => {
            messages.balls_2d.balls.push(vision_2d::Ball {
                center: centre,
                confidence,
            });
            if let Some([x, y]) = detection.ground_m {
                messages.balls.balls.push(vision_3d::Ball {
                    center: Point {
                        x: x as f64,
                        y: y as f64,
                        z: ball_radius_m as f64,
                    },
                    confidence,
                });
            }
        }
        "goalpost" => {
            let attributes = GoalpostAttributes::default();
            messages.goalposts_2d.posts.push(vision_2d::Goalpost {
                bb: image_box,
                attributes,
                confidence,
            });
            if let Some(bb) = on_ground {
                messages.goalposts.posts.push(vision_3d::Goalpost {
                    bb,
                    attributes,
                    confidence,
                });
            }
        }
        "robot" => {
            let attributes = RobotAttributes::default();
            messages.robots_2d.robots.push(vision_2d::Robot {
                bb: image_box,
                attributes,
                confidence,
            });
            if let Some(bb) = on_ground {
                messages.robots.robots.push(vision_3d::Robot {
                    bb,
                    attributes,
                    confidence,
                });
            }
        }
        _ => {}
    }
}

/// A box on the ground at `(x, y)`, its x axis along the line of sight.
fn ground_box(x: f32, y: f32, size: Vector3) -> BoundingBox3D {
    let (x, y) = (x as f64, y as f64);
    BoundingBox3D {
        center: Pose {
            position: Point { x, y, z: 0.0 },
            orientation: Quaternion::yaw(y.atan2(x)),
        },
        size,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::report::{FreeSpaceJson, ObjectJson};

    fn obstacles(objects: Vec<ObjectJson>) -> ObstaclesJson {
        ObstaclesJson {
            clusters: objects.len() as u16,
            dropped_points: 0,
            points: Vec::new(),
            objects,
            dropped_objects: 0,
            free_space: FreeSpaceJson {
                bin_deg: 10.0,
                nearest_m: Vec::new(),
            },
        }
    }

    fn detection(class: &str, bbox: [f32; 4], ground_m: Option<[f32; 2]>) -> Detection {
        Detection {
            class: class.into(),
            class_id: 0,
            score: 0.75,
            bbox,
            ground_m,
            distance_m: None,
            bearing_deg: None,
        }
    }

    #[test]
    fn an_empty_frame_still_has_its_obstacle_array() {
        let messages = frame_messages(3.5, &FrameIds::default(), &obstacles(vec![]), None, 0.05);
        assert_eq!(
            messages.obstacles.header.stamp,
            Time {
                sec: 3,
                nanosec: 500_000_000
            }
        );
        assert_eq!(messages.obstacles.header.frame_id, "base_footprint");
        assert!(messages.obstacles.obstacles.is_empty());
        assert_eq!(messages.detector, None);
        // A detector that ran and found nothing: empty arrays, not none.
        let messages = frame_messages(
            0.0,
            &FrameIds::default(),
            &obstacles(vec![]),
            Some(&[]),
            0.05,
        );
        let detector = messages.detector.unwrap();
        assert!(detector.balls.balls.is_empty() && detector.robots_2d.robots.is_empty());
        assert_eq!(detector.robots_2d.header.frame_id, "camera_optical_frame");
    }

    #[test]
    fn an_obstacle_sits_at_its_nearest_point_facing_the_robot() {
        let object = ObjectJson {
            cluster: 1,
            nearest_m: [1.0, 1.0],
            distance_m: 2f32.sqrt(),
            bearing_deg: [40.0, 50.0],
            width_m: 0.3,
            points: 5,
            shadow_points: 0,
        };
        let messages = frame_messages(
            0.0,
            &FrameIds::default(),
            &obstacles(vec![object]),
            None,
            0.05,
        );
        let obstacle = messages.obstacles.obstacles[0];
        assert_eq!(
            obstacle.bb.center.position,
            Point {
                x: 1.0,
                y: 1.0,
                z: 0.0
            }
        );
        // 45° about z.
        let q = obstacle.bb.center.orientation;
        let half = std::f64::consts::FRAC_PI_8;
        assert!((q.z - half.sin()).abs() < 1e-12 && (q.w - half.cos()).abs() < 1e-12);
        assert!((obstacle.bb.size.y - 0.3).abs() < 1e-7);
        assert_eq!(obstacle.confidence.confidence, -1.0);
    }

    #[test]
    fn detections_go_to_their_class_arrays() {
        let detections = [
            detection("ball", [10.0, 20.0, 30.0, 40.0], Some([2.0, 0.0])),
            detection("robot", [0.0, 0.0, 4.0, 8.0], Some([3.0, -1.0])),
            // Above the horizon: in the image only.
            detection("goalpost", [100.0, 0.0, 110.0, 50.0], None),
            detection("referee", [0.0, 0.0, 1.0, 1.0], Some([1.0, 0.0])),
        ];
        let messages = frame_messages(
            1.0,
            &FrameIds::default(),
            &obstacles(vec![]),
            Some(&detections),
            0.05,
        );
        let d = messages.detector.unwrap();
        assert_eq!(
            d.balls.balls[0].center,
            Point {
                x: 2.0,
                y: 0.0,
                z: 0.05f32 as f64
            }
        );
        assert_eq!(d.balls_2d.balls[0].center, Point2D { x: 19.5, y: 29.5 });
        assert_eq!(d.balls_2d.balls[0].confidence.confidence, 0.75);
        assert_eq!(
            d.robots.robots[0].bb.center.position,
            Point {
                x: 3.0,
                y: -1.0,
                z: 0.0
            }
        );
        assert_eq!(
            (
                d.robots_2d.robots[0].bb.size_x,
                d.robots_2d.robots[0].bb.size_y
            ),
            (4.0, 8.0)
        );
        assert!(d.goalposts.posts.is_empty());
        assert_eq!(
            d.goalposts_2d.posts[0].bb.center.position,
            Point2D { x: 104.5, y: 24.5 }
        );
        assert_eq!(d.balls.balls.len() + d.robots.robots.len(), 2);
    }
}
