//! Rust mirrors of the `coalition_msgs` interface package (`msg/msg/*.msg`) and
//! of the standard types they use.
//!
//! Every struct lists its fields in `.msg` order, because CDR has no field
//! names: the order *is* the wire format. Each mirror also carries
//! [`RosType::FIELDS`] (names and ROS types, in order) and
//! [`RosType::CONSTANTS`]; the tests parse the `.msg` files and check both lists
//! against them, and check with a recording serde serializer that the struct
//! serializes exactly those fields, in that order, with those primitive types.
use ros2_client::{Message, MessageTypeName};
use serde::{Deserialize, Serialize};

/// The interface package.
pub const PACKAGE: &str = "coalition_msgs";

/// A mirrored ROS message type.
pub trait RosType {
    /// Package of the type (`coalition_msgs`, `std_msgs`, ...).
    const PACKAGE: &'static str;
    /// Name of the type inside the package (`TaskRequest`).
    const NAME: &'static str;
    /// Fields in CDR order: `(name, ROS type)`, e.g. `("sensing", "float64[]")`.
    const FIELDS: &'static [(&'static str, &'static str)];
    /// Constants: `(name, ROS type, value)`.
    const CONSTANTS: &'static [(&'static str, &'static str, i64)] = &[];

    /// The type name for `create_topic` (`coalition_msgs/msg/TaskRequest`,
    /// which ros2-client turns into `coalition_msgs::msg::dds_::TaskRequest_`).
    fn type_name() -> MessageTypeName {
        MessageTypeName::new(Self::PACKAGE, Self::NAME)
    }
}

/// Declares a mirror: the struct (fields in `.msg` order, each with its ROS
/// type) and its constants, with their [`RosType`] tables and the
/// ros2-client [`Message`] marker, from one list, so that a field is named
/// once.
macro_rules! message {
    (
        $(#[$meta:meta])*
        $name:ident in $pkg:tt {
            $( $(#[$fmeta:meta])* $field:ident : $ty:ty = $ros:literal, )*
        }
        $( constants {
            $( $(#[$cmeta:meta])* $cname:ident : $cty:ty = $cval:expr, $cros:literal; )*
        } )?
    ) => {
        $(#[$meta])*
        pub struct $name {
            $( $(#[$fmeta])* pub $field: $ty, )*
        }

        $( impl $name {
            $( $(#[$cmeta])* pub const $cname: $cty = $cval; )*
        } )?

        impl RosType for $name {
            const PACKAGE: &'static str = $pkg;
            const NAME: &'static str = stringify!($name);
            const FIELDS: &'static [(&'static str, &'static str)] =
                &[ $( (stringify!($field), $ros), )* ];
            const CONSTANTS: &'static [(&'static str, &'static str, i64)] =
                &[ $( $( (stringify!($cname), $cros, $name::$cname as i64), )* )? ];
        }

        impl Message for $name {}
    };
}

message! {
    /// `builtin_interfaces/Time`.
    #[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
    Time in "builtin_interfaces" {
        /// Seconds.
        sec: i32 = "int32",
        /// Nanoseconds, < 1e9.
        nanosec: u32 = "uint32",
    }
}

impl Time {
    /// The system (wall) clock now, as ROS stamps are.
    pub fn now() -> Time {
        Time::from(crate::app::interface::Stamp::now())
    }
}

impl From<crate::app::interface::Stamp> for Time {
    fn from(s: crate::app::interface::Stamp) -> Time {
        Time {
            sec: s.sec,
            nanosec: s.nanosec,
        }
    }
}

message! {
    /// `std_msgs/Header`.
    #[derive(Debug, Clone, PartialEq, Eq, Default, Serialize, Deserialize)]
    Header in "std_msgs" {
        /// Time stamp.
        stamp: Time = "builtin_interfaces/Time",
        /// Coordinate frame.
        frame_id: String = "string",
    }
}

impl Header {
    /// A header stamped now with an empty frame.
    pub fn now() -> Header {
        Header {
            stamp: Time::now(),
            frame_id: String::new(),
        }
    }
}

message! {
    /// `geometry_msgs/Point`.
    #[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
    Point in "geometry_msgs" {
        /// x in metres.
        x: f64 = "float64",
        /// y in metres.
        y: f64 = "float64",
        /// z in metres.
        z: f64 = "float64",
    }
}

impl Point {
    /// As an array `[x, y, z]`.
    pub fn to_array(self) -> [f64; 3] {
        [self.x, self.y, self.z]
    }
}

message! {
    /// `coalition_msgs/RobotCapabilities`.
    #[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
    RobotCapabilities in PACKAGE {
        /// Header.
        header: Header = "std_msgs/Header",
        /// Unique robot id.
        robot_id: String = "string",
        /// Sensing quantities (length r).
        sensing: Vec<f64> = "float64[]",
        /// Actuating quantities (length d).
        actuating: Vec<f64> = "float64[]",
        /// Speed in m/s.
        speed: f64 = "float64",
        /// Deployment cost.
        deployment_cost: f64 = "float64",
    }
}

message! {
    /// `coalition_msgs/RobotBattery`.
    #[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
    RobotBattery in PACKAGE {
        /// Header.
        header: Header = "std_msgs/Header",
        /// Robot id.
        robot_id: String = "string",
        /// Charge in [0, 1].
        percentage: f32 = "float32",
    }
}

message! {
    /// `coalition_msgs/RobotPose`.
    #[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
    RobotPose in PACKAGE {
        /// Header.
        header: Header = "std_msgs/Header",
        /// Robot id.
        robot_id: String = "string",
        /// Position in metres.
        position: Point = "geometry_msgs/Point",
    }
}

message! {
    /// `coalition_msgs/SubTask`.
    #[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
    SubTask in PACKAGE {
        /// Name (echoed in the assignment).
        name: String = "string",
        /// Sensing requirement (length r).
        sensing: Vec<f64> = "float64[]",
        /// Actuating requirement (length d).
        actuating: Vec<f64> = "float64[]",
    }
}

message! {
    /// `coalition_msgs/LocationalConstraint`.
    #[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
    LocationalConstraint in PACKAGE {
        /// Index of the sensing kind.
        sensor: u32 = "uint32",
        /// Index of the actuating kind.
        actuator: u32 = "uint32",
        /// [`Self::SAME`] or [`Self::DIFFERENT`].
        relation: u8 = "uint8",
    }
    constants {
        /// The members carrying both must by themselves supply both requirements.
        SAME: u8 = 0, "uint8";
        /// Two disjoint groups of members supply the two requirements.
        DIFFERENT: u8 = 1, "uint8";
    }
}

message! {
    /// `coalition_msgs/TaskRequest`.
    #[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
    TaskRequest in PACKAGE {
        /// Header.
        header: Header = "std_msgs/Header",
        /// Unique task id.
        task_id: String = "string",
        /// Where the task is.
        target: Point = "geometry_msgs/Point",
        /// Sub-tasks.
        subtasks: Vec<SubTask> = "SubTask[]",
        /// Locational constraints.
        locational_constraints: Vec<LocationalConstraint> = "LocationalConstraint[]",
        /// Most robots allowed (0: no limit).
        max_robots: u32 = "uint32",
        /// Latest arrival allowed in seconds (0: no limit).
        max_time: f64 = "float64",
        /// Highest total cost allowed (0: no limit).
        max_cost: f64 = "float64",
        /// Lowest battery of a candidate (< 0: the node's default).
        min_battery: f32 = "float32",
        /// PROMETHEE II weight of time.
        weight_time: f64 = "float64",
        /// PROMETHEE II weight of cost.
        weight_cost: f64 = "float64",
        /// PROMETHEE II weight of the robot count.
        weight_robots: f64 = "float64",
        /// Coverage mode (`COVERAGE_*`).
        coverage: u8 = "uint8",
        /// Urgency (larger is more urgent; 0: routine).
        priority: u8 = "uint8",
        /// Latest arrival of the last member, seconds (0: none).
        deadline: f64 = "float64",
    }
    constants {
        /// The node's `coverage` parameter.
        COVERAGE_DEFAULT: u8 = 0, "uint8";
        /// The paper's model.
        COVERAGE_TASK: u8 = 1, "uint8";
        /// Every sub-task staffed by its own team.
        COVERAGE_SUBTASKS: u8 = 2, "uint8";
    }
}

message! {
    /// `coalition_msgs/SubTaskAssignment`.
    #[derive(Debug, Clone, PartialEq, Eq, Default, Serialize, Deserialize)]
    SubTaskAssignment in PACKAGE {
        /// Sub-task name, as in the request.
        name: String = "string",
        /// Its members.
        robot_ids: Vec<String> = "string[]",
        /// True when the members cover its requirement.
        covered: bool = "bool",
    }
}

message! {
    /// `coalition_msgs/Leader`: one coordinator instance announcing itself.
    #[derive(Debug, Clone, PartialEq, Eq, Default, Serialize, Deserialize)]
    Leader in PACKAGE {
        /// Header.
        header: Header = "std_msgs/Header",
        /// The term it is active in (a standby: the highest seen).
        term: u32 = "uint32",
        /// Takeover order: lower goes first.
        instance_rank: i32 = "int32",
        /// [`Self::ROLE_ACTIVE`], [`Self::ROLE_STANDBY`] or [`Self::ROLE_SYNCING`].
        role: u8 = "uint8",
        /// The last journal record written or applied.
        journal_seq: u64 = "uint64",
        /// The instance's fully qualified node name.
        node_name: String = "string",
    }
    constants {
        /// Answers and publishes.
        ROLE_ACTIVE: u8 = 0, "uint8";
        /// Holds the active's state; may take over.
        ROLE_STANDBY: u8 = 1, "uint8";
        /// Catching up; may not take over yet.
        ROLE_SYNCING: u8 = 2, "uint8";
    }
}

message! {
    /// `coalition_msgs/JournalRecords`: consecutive journal records of the
    /// active instance, replicated to its standbys.
    #[derive(Debug, Clone, PartialEq, Eq, Default, Serialize, Deserialize)]
    JournalRecords in PACKAGE {
        /// Header.
        header: Header = "std_msgs/Header",
        /// The sender's term.
        term: u32 = "uint32",
        /// The record that `records[0]` directly follows (0: the start).
        after_seq: u64 = "uint64",
        /// One journal record (a JSON line) each.
        records: Vec<String> = "string[]",
    }
}

message! {
    /// `coalition_msgs/CoalitionAssignment`.
    #[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
    CoalitionAssignment in PACKAGE {
        /// Header.
        header: Header = "std_msgs/Header",
        /// Task id of the request answered.
        task_id: String = "string",
        /// [`Self::ASSIGNED`], [`Self::INFEASIBLE`] or [`Self::REJECTED`].
        status: u8 = "uint8",
        /// Why.
        reason: String = "string",
        /// Members, sorted.
        robot_ids: Vec<String> = "string[]",
        /// Members per sub-task.
        subtasks: Vec<SubTaskAssignment> = "SubTaskAssignment[]",
        /// Arrival time of the last member (s).
        time: f64 = "float64",
        /// Total deployment cost.
        cost: f64 = "float64",
        /// Number of members.
        robot_count: u32 = "uint32",
        /// Candidates after filtering.
        candidates: u32 = "uint32",
        /// Size of the feasible front found.
        front_size: u32 = "uint32",
        /// Optimizer wall time (s).
        solve_seconds: f64 = "float64",
        /// Algorithm used (`repair` for a revision made by coalition repair).
        algorithm: String = "string",
        /// 0 for the answer to the request, then 1, 2, ... for each revision of
        /// the same task's coalition (repair after a lost or failed member).
        revision: u32 = "uint32",
        /// The term of the active instance that published it.
        term: u32 = "uint32",
    }
    constants {
        /// A coalition was formed and its members are BUSY.
        ASSIGNED: u8 = 0, "uint8";
        /// Valid request, but no coalition passes.
        INFEASIBLE: u8 = 1, "uint8";
        /// Invalid request; `reason` names the field.
        REJECTED: u8 = 2, "uint8";
    }
}

message! {
    /// `coalition_msgs/RobotStateTransition`.
    #[derive(Debug, Clone, PartialEq, Eq, Default, Serialize, Deserialize)]
    RobotStateTransition in PACKAGE {
        /// Header.
        header: Header = "std_msgs/Header",
        /// Robot id.
        robot_id: String = "string",
        /// State before.
        from_state: u8 = "uint8",
        /// State after.
        to_state: u8 = "uint8",
        /// Task concerned (empty when none).
        task_id: String = "string",
        /// Why.
        reason: String = "string",
        /// The term of the active instance that published it.
        term: u32 = "uint32",
    }
    constants {
        /// Available.
        IDLE: u8 = 0, "uint8";
        /// Locked during an optimization.
        ALLOCATED: u8 = 1, "uint8";
        /// Performing a task.
        BUSY: u8 = 2, "uint8";
        /// Silent for too long.
        OFFLINE: u8 = 3, "uint8";
    }
}

message! {
    /// `coalition_msgs/RobotStateSnapshot`: one chunk of every robot's state.
    #[derive(Debug, Clone, PartialEq, Eq, Default, Serialize, Deserialize)]
    RobotStateSnapshot in PACKAGE {
        /// Header (the snapshot's time, the same in all its chunks).
        header: Header = "std_msgs/Header",
        /// Snapshot number.
        snapshot: u32 = "uint32",
        /// This chunk, `0..chunks`.
        chunk: u32 = "uint32",
        /// Chunks of the snapshot.
        chunks: u32 = "uint32",
        /// Robots in the whole snapshot.
        robots: u32 = "uint32",
        /// Robot ids of this chunk.
        robot_ids: Vec<String> = "string[]",
        /// Their states (`RobotStateTransition` codes).
        states: Vec<u8> = "uint8[]",
        /// Their task ids (empty when none).
        task_ids: Vec<String> = "string[]",
    }
}

message! {
    /// `coalition_msgs/TaskEvent`.
    #[derive(Debug, Clone, PartialEq, Eq, Default, Serialize, Deserialize)]
    TaskEvent in PACKAGE {
        /// Header.
        header: Header = "std_msgs/Header",
        /// Task id.
        task_id: String = "string",
        /// [`Self::COMPLETED`], [`Self::FAILED`] or [`Self::CANCELLED`].
        event: u8 = "uint8",
        /// Members concerned (empty: all).
        robot_ids: Vec<String> = "string[]",
    }
    constants {
        /// The task was completed.
        COMPLETED: u8 = 0, "uint8";
        /// The task failed.
        FAILED: u8 = 1, "uint8";
        /// The task was cancelled.
        CANCELLED: u8 = 2, "uint8";
    }
}

message! {
    /// `coalition_msgs/FleetStatus`.
    #[derive(Debug, Clone, PartialEq, Eq, Default, Serialize, Deserialize)]
    FleetStatus in PACKAGE {
        /// Header.
        header: Header = "std_msgs/Header",
        /// Robots with at least one message received.
        robots_known: u32 = "uint32",
        /// Idle robots.
        idle: u32 = "uint32",
        /// Allocated robots.
        allocated: u32 = "uint32",
        /// Busy robots.
        busy: u32 = "uint32",
        /// Offline robots.
        offline: u32 = "uint32",
        /// Requests waiting for the optimizer.
        tasks_queued: u32 = "uint32",
        /// Tasks with busy members.
        tasks_active: u32 = "uint32",
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::BTreeMap;

    // ------------------------------------------------------------ .msg parsing

    /// A parsed `.msg` file: fields and constants in order.
    #[derive(Debug, Default)]
    struct MsgFile {
        fields: Vec<(String, String)>,
        constants: Vec<(String, String, i64)>,
    }

    fn parse_msg(text: &str) -> MsgFile {
        let mut out = MsgFile::default();
        for raw in text.lines() {
            let line = raw.split('#').next().unwrap_or("").trim();
            if line.is_empty() {
                continue;
            }
            let mut parts = line.splitn(2, char::is_whitespace);
            let ty = parts.next().unwrap().trim().to_string();
            let rest = parts.next().unwrap_or("").trim();
            if let Some((name, value)) = rest.split_once('=') {
                let v: i64 = value.trim().parse().expect("integer constant");
                out.constants.push((name.trim().to_string(), ty, v));
            } else {
                // a default value may follow the name
                let name = rest.split_whitespace().next().unwrap().to_string();
                out.fields.push((name, ty));
            }
        }
        out
    }

    fn msg_dir() -> std::path::PathBuf {
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("msg/msg")
    }

    type Fields = &'static [(&'static str, &'static str)];
    type Constants = &'static [(&'static str, &'static str, i64)];

    /// FIELDS and CONSTANTS of every coalition_msgs mirror, by type name.
    fn mirrors() -> BTreeMap<&'static str, (Fields, Constants)> {
        fn e<T: RosType>() -> (&'static str, (Fields, Constants)) {
            (T::NAME, (T::FIELDS, T::CONSTANTS))
        }
        [
            e::<RobotCapabilities>(),
            e::<RobotBattery>(),
            e::<RobotPose>(),
            e::<SubTask>(),
            e::<LocationalConstraint>(),
            e::<TaskRequest>(),
            e::<SubTaskAssignment>(),
            e::<CoalitionAssignment>(),
            e::<RobotStateTransition>(),
            e::<RobotStateSnapshot>(),
            e::<TaskEvent>(),
            e::<FleetStatus>(),
            e::<Leader>(),
            e::<JournalRecords>(),
        ]
        .into_iter()
        .collect()
    }

    #[test]
    fn every_msg_file_has_a_matching_mirror() {
        let mirrors = mirrors();
        let mut seen = Vec::new();
        for entry in std::fs::read_dir(msg_dir()).expect("msg/msg exists") {
            let path = entry.unwrap().path();
            if path.extension().and_then(|e| e.to_str()) != Some("msg") {
                continue;
            }
            let name = path.file_stem().unwrap().to_str().unwrap().to_string();
            let parsed = parse_msg(&std::fs::read_to_string(&path).unwrap());
            let (fields, constants) = mirrors
                .get(name.as_str())
                .unwrap_or_else(|| panic!("no Rust mirror for {name}.msg"));
            let want: Vec<(String, String)> = fields
                .iter()
                .map(|(n, t)| (n.to_string(), t.to_string()))
                .collect();
            assert_eq!(parsed.fields, want, "fields of {name}");
            let want: Vec<(String, String, i64)> = constants
                .iter()
                .map(|(n, t, v)| (n.to_string(), t.to_string(), *v))
                .collect();
            assert_eq!(parsed.constants, want, "constants of {name}");
            seen.push(name);
        }
        seen.sort();
        let mut all: Vec<String> = mirrors.keys().map(|s| s.to_string()).collect();
        all.sort();
        assert_eq!(seen, all, "a mirror without a .msg file");
    }

    #[test]
    fn type_names_follow_the_dds_mangling() {
        assert_eq!(
            TaskRequest::type_name().dds_msg_type(),
            "coalition_msgs::msg::dds_::TaskRequest_"
        );
        assert_eq!(
            FleetStatus::type_name().dds_msg_type(),
            "coalition_msgs::msg::dds_::FleetStatus_"
        );
    }

    // ------------------------------------------- a serde serializer that records

    /// The shape a value serialized to.
    #[derive(Debug, Clone, PartialEq)]
    enum Shape {
        Prim(&'static str),
        Seq(Vec<Shape>),
        Struct(&'static str, Vec<(&'static str, Shape)>),
    }

    #[derive(Debug)]
    struct Unsupported(String);
    impl std::fmt::Display for Unsupported {
        fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
            f.write_str(&self.0)
        }
    }
    impl std::error::Error for Unsupported {}
    impl serde::ser::Error for Unsupported {
        fn custom<T: std::fmt::Display>(msg: T) -> Self {
            Unsupported(msg.to_string())
        }
    }

    struct Rec;
    struct SeqRec(Vec<Shape>);
    struct StructRec(&'static str, Vec<(&'static str, Shape)>);

    macro_rules! prim {
        ($f:ident, $t:ty, $n:expr) => {
            fn $f(self, _v: $t) -> Result<Shape, Unsupported> {
                Ok(Shape::Prim($n))
            }
        };
    }

    impl serde::Serializer for Rec {
        type Ok = Shape;
        type Error = Unsupported;
        type SerializeSeq = SeqRec;
        type SerializeTuple = SeqRec;
        type SerializeTupleStruct = serde::ser::Impossible<Shape, Unsupported>;
        type SerializeTupleVariant = serde::ser::Impossible<Shape, Unsupported>;
        type SerializeMap = serde::ser::Impossible<Shape, Unsupported>;
        type SerializeStruct = StructRec;
        type SerializeStructVariant = serde::ser::Impossible<Shape, Unsupported>;
        prim!(serialize_bool, bool, "bool");
        prim!(serialize_i8, i8, "int8");
        prim!(serialize_i16, i16, "int16");
        prim!(serialize_i32, i32, "int32");
        prim!(serialize_i64, i64, "int64");
        prim!(serialize_u8, u8, "uint8");
        prim!(serialize_u16, u16, "uint16");
        prim!(serialize_u32, u32, "uint32");
        prim!(serialize_u64, u64, "uint64");
        prim!(serialize_f32, f32, "float32");
        prim!(serialize_f64, f64, "float64");
        prim!(serialize_char, char, "char");
        prim!(serialize_str, &str, "string");
        prim!(serialize_bytes, &[u8], "bytes");
        fn serialize_none(self) -> Result<Shape, Unsupported> {
            Err(Unsupported("Option".into()))
        }
        fn serialize_some<T: ?Sized + Serialize>(self, _: &T) -> Result<Shape, Unsupported> {
            Err(Unsupported("Option".into()))
        }
        fn serialize_unit(self) -> Result<Shape, Unsupported> {
            Err(Unsupported("unit".into()))
        }
        fn serialize_unit_struct(self, _: &'static str) -> Result<Shape, Unsupported> {
            Err(Unsupported("unit struct".into()))
        }
        fn serialize_unit_variant(
            self,
            _: &'static str,
            _: u32,
            _: &'static str,
        ) -> Result<Shape, Unsupported> {
            Err(Unsupported("enum".into()))
        }
        fn serialize_newtype_struct<T: ?Sized + Serialize>(
            self,
            _: &'static str,
            _: &T,
        ) -> Result<Shape, Unsupported> {
            Err(Unsupported("newtype".into()))
        }
        fn serialize_newtype_variant<T: ?Sized + Serialize>(
            self,
            _: &'static str,
            _: u32,
            _: &'static str,
            _: &T,
        ) -> Result<Shape, Unsupported> {
            Err(Unsupported("enum".into()))
        }
        fn serialize_seq(self, _: Option<usize>) -> Result<SeqRec, Unsupported> {
            Ok(SeqRec(Vec::new()))
        }
        fn serialize_tuple(self, _: usize) -> Result<SeqRec, Unsupported> {
            Err(Unsupported("tuple".into()))
        }
        fn serialize_tuple_struct(
            self,
            _: &'static str,
            _: usize,
        ) -> Result<Self::SerializeTupleStruct, Unsupported> {
            Err(Unsupported("tuple struct".into()))
        }
        fn serialize_tuple_variant(
            self,
            _: &'static str,
            _: u32,
            _: &'static str,
            _: usize,
        ) -> Result<Self::SerializeTupleVariant, Unsupported> {
            Err(Unsupported("enum".into()))
        }
        fn serialize_map(self, _: Option<usize>) -> Result<Self::SerializeMap, Unsupported> {
            Err(Unsupported("map".into()))
        }
        fn serialize_struct(self, name: &'static str, _: usize) -> Result<StructRec, Unsupported> {
            Ok(StructRec(name, Vec::new()))
        }
        fn serialize_struct_variant(
            self,
            _: &'static str,
            _: u32,
            _: &'static str,
            _: usize,
        ) -> Result<Self::SerializeStructVariant, Unsupported> {
            Err(Unsupported("enum".into()))
        }
    }

    impl serde::ser::SerializeSeq for SeqRec {
        type Ok = Shape;
        type Error = Unsupported;
        fn serialize_element<T: ?Sized + Serialize>(&mut self, v: &T) -> Result<(), Unsupported> {
            self.0.push(v.serialize(Rec)?);
            Ok(())
        }
        fn end(self) -> Result<Shape, Unsupported> {
            Ok(Shape::Seq(self.0))
        }
    }
    impl serde::ser::SerializeTuple for SeqRec {
        type Ok = Shape;
        type Error = Unsupported;
        fn serialize_element<T: ?Sized + Serialize>(&mut self, v: &T) -> Result<(), Unsupported> {
            self.0.push(v.serialize(Rec)?);
            Ok(())
        }
        fn end(self) -> Result<Shape, Unsupported> {
            Ok(Shape::Seq(self.0))
        }
    }
    impl serde::ser::SerializeStruct for StructRec {
        type Ok = Shape;
        type Error = Unsupported;
        fn serialize_field<T: ?Sized + Serialize>(
            &mut self,
            key: &'static str,
            v: &T,
        ) -> Result<(), Unsupported> {
            self.1.push((key, v.serialize(Rec)?));
            Ok(())
        }
        fn end(self) -> Result<Shape, Unsupported> {
            Ok(Shape::Struct(self.0, self.1))
        }
    }

    /// FIELDS of every mirrored type (standard ones included), by NAME.
    fn all_fields() -> BTreeMap<&'static str, Fields> {
        let mut m: BTreeMap<&'static str, Fields> =
            mirrors().into_iter().map(|(k, (f, _))| (k, f)).collect();
        m.insert(Time::NAME, Time::FIELDS);
        m.insert(Header::NAME, Header::FIELDS);
        m.insert(Point::NAME, Point::FIELDS);
        m
    }

    /// Checks that `shape` is what the ROS type `ty` serializes to.
    fn check_shape(ty: &str, shape: &Shape, path: &str) {
        let fields = all_fields();
        if let Some(elem) = ty.strip_suffix("[]") {
            match shape {
                Shape::Seq(items) => {
                    assert!(
                        !items.is_empty(),
                        "{path}: sample sequence is empty, cannot check its element type"
                    );
                    for (i, it) in items.iter().enumerate() {
                        check_shape(elem, it, &format!("{path}[{i}]"));
                    }
                }
                other => panic!("{path}: expected a sequence of {elem}, got {other:?}"),
            }
            return;
        }
        let base = ty.rsplit('/').next().unwrap_or(ty);
        if let Some(spec) = fields.get(base) {
            match shape {
                Shape::Struct(name, got) => {
                    assert_eq!(*name, base, "{path}: struct name");
                    let names: Vec<&str> = got.iter().map(|(n, _)| *n).collect();
                    let want: Vec<&str> = spec.iter().map(|(n, _)| *n).collect();
                    assert_eq!(names, want, "{path}: field order of {base}");
                    for ((n, s), (_, t)) in got.iter().zip(spec.iter()) {
                        check_shape(t, s, &format!("{path}.{n}"));
                    }
                }
                other => panic!("{path}: expected struct {base}, got {other:?}"),
            }
            return;
        }
        const PRIMITIVES: &[&str] = &[
            "bool", "int8", "int16", "int32", "int64", "uint8", "uint16", "uint32", "uint64",
            "float32", "float64", "string",
        ];
        assert!(PRIMITIVES.contains(&ty), "{path}: unknown ROS type {ty}");
        match shape {
            Shape::Prim(p) => assert_eq!(*p, ty, "{path}: primitive type"),
            other => panic!("{path}: expected {ty}, got {other:?}"),
        }
    }

    fn header() -> Header {
        Header {
            stamp: Time { sec: 1, nanosec: 2 },
            frame_id: "map".into(),
        }
    }

    fn samples() -> Vec<(&'static str, Shape)> {
        fn rec<T: RosType + Serialize>(v: &T) -> (&'static str, Shape) {
            (T::NAME, v.serialize(Rec).expect("serializable"))
        }
        let sub = SubTask {
            name: "s".into(),
            sensing: vec![1.0],
            actuating: vec![2.0],
        };
        let lc = LocationalConstraint {
            sensor: 0,
            actuator: 1,
            relation: LocationalConstraint::SAME,
        };
        let sta = SubTaskAssignment {
            name: "s".into(),
            robot_ids: vec!["r".into()],
            covered: true,
        };
        vec![
            rec(&RobotCapabilities {
                header: header(),
                robot_id: "r".into(),
                sensing: vec![1.0],
                actuating: vec![1.0],
                speed: 1.0,
                deployment_cost: 1.0,
            }),
            rec(&RobotBattery {
                header: header(),
                robot_id: "r".into(),
                percentage: 0.5,
            }),
            rec(&RobotPose {
                header: header(),
                robot_id: "r".into(),
                position: Point::default(),
            }),
            rec(&sub),
            rec(&lc),
            rec(&TaskRequest {
                header: header(),
                task_id: "t".into(),
                subtasks: vec![sub.clone()],
                locational_constraints: vec![lc],
                ..TaskRequest::default()
            }),
            rec(&sta),
            rec(&CoalitionAssignment {
                header: header(),
                robot_ids: vec!["r".into()],
                subtasks: vec![sta.clone()],
                ..CoalitionAssignment::default()
            }),
            rec(&RobotStateTransition {
                header: header(),
                ..RobotStateTransition::default()
            }),
            rec(&RobotStateSnapshot {
                header: header(),
                robot_ids: vec!["r".into()],
                states: vec![RobotStateTransition::BUSY],
                task_ids: vec!["t".into()],
                ..RobotStateSnapshot::default()
            }),
            rec(&TaskEvent {
                header: header(),
                robot_ids: vec!["r".into()],
                ..TaskEvent::default()
            }),
            rec(&FleetStatus {
                header: header(),
                ..FleetStatus::default()
            }),
            rec(&Leader {
                header: header(),
                ..Leader::default()
            }),
            rec(&JournalRecords {
                header: header(),
                records: vec!["{}".into()],
                ..JournalRecords::default()
            }),
        ]
    }

    #[test]
    fn structs_serialize_the_fields_in_msg_order_with_msg_types() {
        let samples = samples();
        assert_eq!(samples.len(), mirrors().len(), "a sample per mirror");
        for (name, shape) in &samples {
            check_shape(name, shape, name);
        }
    }

    #[test]
    fn cdr_round_trip() {
        use rustdds::serialization::{deserialize_from_cdr_with_rep_id, to_writer_with_rep_id};
        use rustdds::RepresentationIdentifier as Rep;
        fn ser<T: Serialize>(v: &T) -> Vec<u8> {
            let mut out = Vec::new();
            to_writer_with_rep_id(&mut out, v, Rep::CDR_LE).expect("ser");
            out
        }
        let req = TaskRequest {
            header: header(),
            task_id: "tâche-1".into(),
            target: Point {
                x: 1.0,
                y: -2.0,
                z: 0.5,
            },
            subtasks: vec![SubTask {
                name: "search".into(),
                sensing: vec![1.0, 0.0, 2.0],
                actuating: vec![],
            }],
            locational_constraints: vec![LocationalConstraint {
                sensor: 2,
                actuator: 0,
                relation: LocationalConstraint::DIFFERENT,
            }],
            max_robots: 7,
            max_time: 0.0,
            max_cost: 1e9,
            min_battery: -1.0,
            weight_time: 1.0,
            weight_cost: 0.5,
            weight_robots: 0.0,
            coverage: TaskRequest::COVERAGE_TASK,
            priority: 3,
            deadline: 120.5,
        };
        let bytes = ser(&req);
        let (back, _): (TaskRequest, usize) =
            deserialize_from_cdr_with_rep_id(&bytes, Rep::CDR_LE).expect("de");
        assert_eq!(back, req);
        // FleetStatus: header (8 + 4 + 0 chars + nul = 13 -> pad to 16) + 7 u32
        let fs = FleetStatus::default();
        let bytes = ser(&fs);
        assert_eq!(bytes.len(), 16 + 7 * 4);
    }
}
