"""ROS 2's messages as Cyclone DDS types, for a node without rclpy (``cyclonedds`` from PyPI).

A ROS 2 node on Cyclone DDS (``RMW_IMPLEMENTATION=rmw_cyclonedds_cpp``, the default of several
distributions) puts topic ``/name`` on the DDS topic ``rt/name`` with type ``pkg::msg::dds_::Type_``, and
lays each message out as its ``.msg`` file in field order. These structs are those layouts:
builtin_interfaces/Time, std_msgs/Header, geometry_msgs/{Point, Quaternion, Pose, PoseWithCovariance,
Vector3, Twist, TwistWithCovariance, PoseStamped}, nav_msgs/Odometry and people_msgs/{Person, People}
(the ROS 2 port of wg-perception/people: a person's name, position, velocity, reliability and tags).
"""


from dataclasses import dataclass, field

from cyclonedds.idl import IdlStruct
from cyclonedds.idl.types import array, float64, int32, sequence, uint32


def dds_topic(name: str) -> str:
    """The DDS topic of a ROS 2 topic name: "/cmd_vel" -> "rt/cmd_vel"."""
    return "rt/" + name.lstrip("/")


@dataclass
class Time(IdlStruct, typename="builtin_interfaces::msg::dds_::Time_"):
    sec: int32 = 0
    nanosec: uint32 = 0


@dataclass
class Header(IdlStruct, typename="std_msgs::msg::dds_::Header_"):
    stamp: Time = field(default_factory=Time)
    frame_id: str = ""


@dataclass
class Point(IdlStruct, typename="geometry_msgs::msg::dds_::Point_"):
    x: float64 = 0.0
    y: float64 = 0.0
    z: float64 = 0.0


@dataclass
class Quaternion(IdlStruct, typename="geometry_msgs::msg::dds_::Quaternion_"):
    x: float64 = 0.0
    y: float64 = 0.0
    z: float64 = 0.0
    w: float64 = 1.0


@dataclass
class Pose(IdlStruct, typename="geometry_msgs::msg::dds_::Pose_"):
    position: Point = field(default_factory=Point)
    orientation: Quaternion = field(default_factory=Quaternion)


@dataclass
class PoseWithCovariance(IdlStruct, typename="geometry_msgs::msg::dds_::PoseWithCovariance_"):
    pose: Pose = field(default_factory=Pose)
    covariance: array[float64, 36] = field(default_factory=lambda: [0.0] * 36)


@dataclass
class Vector3(IdlStruct, typename="geometry_msgs::msg::dds_::Vector3_"):
    x: float64 = 0.0
    y: float64 = 0.0
    z: float64 = 0.0


@dataclass
class Twist(IdlStruct, typename="geometry_msgs::msg::dds_::Twist_"):
    linear: Vector3 = field(default_factory=Vector3)
    angular: Vector3 = field(default_factory=Vector3)


@dataclass
class TwistWithCovariance(IdlStruct, typename="geometry_msgs::msg::dds_::TwistWithCovariance_"):
    twist: Twist = field(default_factory=Twist)
    covariance: array[float64, 36] = field(default_factory=lambda: [0.0] * 36)


@dataclass
class PoseStamped(IdlStruct, typename="geometry_msgs::msg::dds_::PoseStamped_"):
    header: Header = field(default_factory=Header)
    pose: Pose = field(default_factory=Pose)


@dataclass
class Odometry(IdlStruct, typename="nav_msgs::msg::dds_::Odometry_"):
    header: Header = field(default_factory=Header)
    child_frame_id: str = ""
    pose: PoseWithCovariance = field(default_factory=PoseWithCovariance)
    twist: TwistWithCovariance = field(default_factory=TwistWithCovariance)


@dataclass
class Person(IdlStruct, typename="people_msgs::msg::dds_::Person_"):
    name: str = ""
    position: Point = field(default_factory=Point)
    velocity: Point = field(default_factory=Point)
    reliability: float64 = 1.0
    tagnames: sequence[str] = field(default_factory=list)
    tags: sequence[str] = field(default_factory=list)


@dataclass
class People(IdlStruct, typename="people_msgs::msg::dds_::People_"):
    header: Header = field(default_factory=Header)
    people: sequence[Person] = field(default_factory=list)
