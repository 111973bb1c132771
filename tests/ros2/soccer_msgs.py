"""The ROS 2 messages pitchvision speaks, as Cyclone DDS IDL dataclasses
under ROS 2's DDS names (`pkg::msg::dds_::Type_`), field for field in the
order of their .msg files (the CDR layout); see host/src/ros2/msgs.rs.

Written from the message definitions of ros2/common_interfaces,
ros-perception/vision_msgs 4.x and ros-sports/soccer_interfaces, not from
the Rust side, so that the interoperability test checks both against the
same definitions.
"""

from dataclasses import dataclass, field

from cyclonedds.idl import IdlStruct
from cyclonedds.idl import types


def _name(package, name):
    return f"{package}::msg::dds_::{name}_"


@dataclass
class Time(IdlStruct, typename=_name("builtin_interfaces", "Time")):
    sec: types.int32 = 0
    nanosec: types.uint32 = 0


@dataclass
class Header(IdlStruct, typename=_name("std_msgs", "Header")):
    stamp: Time = field(default_factory=Time)
    frame_id: str = ""


@dataclass
class Point(IdlStruct, typename=_name("geometry_msgs", "Point")):
    x: types.float64 = 0.0
    y: types.float64 = 0.0
    z: types.float64 = 0.0


@dataclass
class Vector3(IdlStruct, typename=_name("geometry_msgs", "Vector3")):
    x: types.float64 = 0.0
    y: types.float64 = 0.0
    z: types.float64 = 0.0


@dataclass
class Quaternion(IdlStruct, typename=_name("geometry_msgs", "Quaternion")):
    x: types.float64 = 0.0
    y: types.float64 = 0.0
    z: types.float64 = 0.0
    w: types.float64 = 1.0


@dataclass
class Pose(IdlStruct, typename=_name("geometry_msgs", "Pose")):
    position: Point = field(default_factory=Point)
    orientation: Quaternion = field(default_factory=Quaternion)


@dataclass
class Transform(IdlStruct, typename=_name("geometry_msgs", "Transform")):
    translation: Vector3 = field(default_factory=Vector3)
    rotation: Quaternion = field(default_factory=Quaternion)


@dataclass
class TransformStamped(IdlStruct, typename=_name("geometry_msgs", "TransformStamped")):
    header: Header = field(default_factory=Header)
    child_frame_id: str = ""
    transform: Transform = field(default_factory=Transform)


@dataclass
class TFMessage(IdlStruct, typename=_name("tf2_msgs", "TFMessage")):
    transforms: types.sequence[TransformStamped] = field(default_factory=list)


@dataclass
class Point2D(IdlStruct, typename=_name("vision_msgs", "Point2D")):
    x: types.float64 = 0.0
    y: types.float64 = 0.0


@dataclass
class Pose2D(IdlStruct, typename=_name("vision_msgs", "Pose2D")):
    position: Point2D = field(default_factory=Point2D)
    theta: types.float64 = 0.0


@dataclass
class BoundingBox2D(IdlStruct, typename=_name("vision_msgs", "BoundingBox2D")):
    center: Pose2D = field(default_factory=Pose2D)
    size_x: types.float64 = 0.0
    size_y: types.float64 = 0.0


@dataclass
class BoundingBox3D(IdlStruct, typename=_name("vision_msgs", "BoundingBox3D")):
    center: Pose = field(default_factory=Pose)
    size: Vector3 = field(default_factory=Vector3)


@dataclass
class Confidence(IdlStruct, typename=_name("soccer_vision_attribute_msgs", "Confidence")):
    confidence: types.float32 = -1.0


@dataclass
class RobotAttributes(IdlStruct, typename=_name("soccer_vision_attribute_msgs", "Robot")):
    player_number: types.uint8 = 0
    team: types.uint8 = 0
    state: types.uint8 = 0
    facing: types.uint8 = 0


@dataclass
class GoalpostAttributes(IdlStruct, typename=_name("soccer_vision_attribute_msgs", "Goalpost")):
    side: types.uint8 = 0
    team: types.uint8 = 0


# soccer_vision_3d_msgs
@dataclass
class Ball3D(IdlStruct, typename=_name("soccer_vision_3d_msgs", "Ball")):
    center: Point = field(default_factory=Point)
    confidence: Confidence = field(default_factory=Confidence)


@dataclass
class BallArray3D(IdlStruct, typename=_name("soccer_vision_3d_msgs", "BallArray")):
    header: Header = field(default_factory=Header)
    balls: types.sequence[Ball3D] = field(default_factory=list)


@dataclass
class Goalpost3D(IdlStruct, typename=_name("soccer_vision_3d_msgs", "Goalpost")):
    bb: BoundingBox3D = field(default_factory=BoundingBox3D)
    attributes: GoalpostAttributes = field(default_factory=GoalpostAttributes)
    confidence: Confidence = field(default_factory=Confidence)


@dataclass
class GoalpostArray3D(IdlStruct, typename=_name("soccer_vision_3d_msgs", "GoalpostArray")):
    header: Header = field(default_factory=Header)
    posts: types.sequence[Goalpost3D] = field(default_factory=list)


@dataclass
class Obstacle3D(IdlStruct, typename=_name("soccer_vision_3d_msgs", "Obstacle")):
    bb: BoundingBox3D = field(default_factory=BoundingBox3D)
    confidence: Confidence = field(default_factory=Confidence)


@dataclass
class ObstacleArray3D(IdlStruct, typename=_name("soccer_vision_3d_msgs", "ObstacleArray")):
    header: Header = field(default_factory=Header)
    obstacles: types.sequence[Obstacle3D] = field(default_factory=list)


@dataclass
class Robot3D(IdlStruct, typename=_name("soccer_vision_3d_msgs", "Robot")):
    bb: BoundingBox3D = field(default_factory=BoundingBox3D)
    attributes: RobotAttributes = field(default_factory=RobotAttributes)
    confidence: Confidence = field(default_factory=Confidence)


@dataclass
class RobotArray3D(IdlStruct, typename=_name("soccer_vision_3d_msgs", "RobotArray")):
    header: Header = field(default_factory=Header)
    robots: types.sequence[Robot3D] = field(default_factory=list)


# soccer_vision_2d_msgs
@dataclass
class Ball2D(IdlStruct, typename=_name("soccer_vision_2d_msgs", "Ball")):
    center: Point2D = field(default_factory=Point2D)
    confidence: Confidence = field(default_factory=Confidence)


@dataclass
class BallArray2D(IdlStruct, typename=_name("soccer_vision_2d_msgs", "BallArray")):
    header: Header = field(default_factory=Header)
    balls: types.sequence[Ball2D] = field(default_factory=list)


@dataclass
class Goalpost2D(IdlStruct, typename=_name("soccer_vision_2d_msgs", "Goalpost")):
    bb: BoundingBox2D = field(default_factory=BoundingBox2D)
    attributes: GoalpostAttributes = field(default_factory=GoalpostAttributes)
    confidence: Confidence = field(default_factory=Confidence)


@dataclass
class GoalpostArray2D(IdlStruct, typename=_name("soccer_vision_2d_msgs", "GoalpostArray")):
    header: Header = field(default_factory=Header)
    posts: types.sequence[Goalpost2D] = field(default_factory=list)


@dataclass
class Robot2D(IdlStruct, typename=_name("soccer_vision_2d_msgs", "Robot")):
    bb: BoundingBox2D = field(default_factory=BoundingBox2D)
    attributes: RobotAttributes = field(default_factory=RobotAttributes)
    confidence: Confidence = field(default_factory=Confidence)


@dataclass
class RobotArray2D(IdlStruct, typename=_name("soccer_vision_2d_msgs", "RobotArray")):
    header: Header = field(default_factory=Header)
    robots: types.sequence[Robot2D] = field(default_factory=list)


# Topic (ROS name) → type, as pitchvision publishes them.
TOPICS = {
    "obstacles_relative": ObstacleArray3D,
    "balls_relative": BallArray3D,
    "goal_posts_relative": GoalpostArray3D,
    "robots_relative": RobotArray3D,
    "balls_in_image": BallArray2D,
    "goal_posts_in_image": GoalpostArray2D,
    "robots_in_image": RobotArray2D,
}
