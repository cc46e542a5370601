//! The node's RViz picture on `coalition/markers`
//! (`visualization_msgs/MarkerArray`): what is drawn, and how a picture is cut
//! into messages small enough to arrive.
//!
//! # What is drawn (namespaces)
//!
//! - `robots`: every robot whose position is known, as `SPHERE_LIST`
//!   markers (ids 0, 1, ...: one per chunk of robots), each sphere coloured
//!   by the robot's state: IDLE green, ALLOCATED yellow, BUSY blue, OFFLINE
//!   grey.
//! - `targets`: a flat cylinder at each task's target, coloured by its
//!   status: QUEUED yellow, ASSIGNED blue, INFEASIBLE orange, REJECTED red.
//! - `teams`: a `LINE_LIST` per task from each busy member to the target.
//! - `labels`: a `TEXT_VIEW_FACING` above each target: task id, status, the
//!   member count and the revision.
//!
//! A task keeps the same marker id in `targets`, `teams` and `labels` while it
//! is shown; it disappears (a `DELETE` of its markers) when a `TaskEvent`
//! COMPLETED or CANCELLED ends it, or [`FINISHED_VISIBLE_S`] after a REJECTED
//! or a first INFEASIBLE answer. Sizes follow the fleet's extent (a sphere is
//! 1/150 of the diagonal of the box holding robots and targets), so a fleet
//! spread over metres or kilometres looks the same.
//!
//! # Chunking
//!
//! One picture is several `MarkerArray` messages with the same
//! `header.stamp`, none larger than [`MAX_MESSAGE_BYTES`] (by
//! [`Marker::cdr_size_bound`]). RustDDS to rclpy, messages over about 200 KB
//! were lost with Fast DDS's default socket buffer, which RViz and most users
//! have; 64 KiB leaves a factor of three (1,600 robots a message). A picture of
//! 10,000 robots is 7 messages.
use std::collections::{BTreeMap, HashMap, HashSet};

use crate::core::fleet::{Fleet, RobotState};

use super::marker_msgs::{ColorRGBA, Marker, MarkerArray, Pose, Vector3};
use super::msgs::{Header, Point, TaskEvent, TaskRequest};
use crate::app::{Answer, Status as AnswerStatus};

/// Largest marker message, bytes of CDR.
pub const MAX_MESSAGE_BYTES: usize = 64 * 1024;

/// How long a REJECTED or INFEASIBLE (first answer) task stays on the
/// picture, seconds.
pub const FINISHED_VISIBLE_S: f64 = 10.0;

/// What a task shows as.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Status {
    Queued,
    Assigned,
    Infeasible,
    Rejected,
}

impl Status {
    fn label(self) -> &'static str {
        match self {
            Status::Queued => "QUEUED",
            Status::Assigned => "ASSIGNED",
            Status::Infeasible => "INFEASIBLE",
            Status::Rejected => "REJECTED",
        }
    }

    fn color(self) -> ColorRGBA {
        match self {
            Status::Queued => rgb(1.0, 0.8, 0.0),
            Status::Assigned => rgb(0.2, 0.45, 1.0),
            Status::Infeasible => rgb(1.0, 0.5, 0.0),
            Status::Rejected => rgb(0.9, 0.1, 0.1),
        }
    }
}

fn rgb(r: f32, g: f32, b: f32) -> ColorRGBA {
    ColorRGBA { r, g, b, a: 1.0 }
}

fn state_color(s: RobotState) -> ColorRGBA {
    match s {
        RobotState::Idle => rgb(0.2, 0.8, 0.2),
        RobotState::Allocated => rgb(1.0, 0.8, 0.0),
        RobotState::Busy => rgb(0.2, 0.45, 1.0),
        RobotState::Offline => rgb(0.5, 0.5, 0.5),
    }
}

#[derive(Debug, Clone)]
struct TaskView {
    id: i32,
    target: [f64; 3],
    status: Status,
    members: usize,
    revision: u32,
    /// When a REJECTED / first INFEASIBLE answer came (then it expires).
    finished_at: Option<f64>,
}

/// The tasks as the picture shows them, and what the last picture held.
#[derive(Debug, Default)]
pub struct Scene {
    tasks: BTreeMap<String, TaskView>,
    next_id: i32,
    /// `(ns, id)` of every marker of the last picture.
    shown: HashSet<(&'static str, i32)>,
}

const NS_ROBOTS: &str = "robots";
const NS_TARGETS: &str = "targets";
const NS_TEAMS: &str = "teams";
const NS_LABELS: &str = "labels";

impl Scene {
    /// An empty scene.
    pub fn new() -> Scene {
        Scene::default()
    }

    /// Tasks on the picture.
    pub fn task_count(&self) -> usize {
        self.tasks.len()
    }

    /// A request arrived: a new task id shows as QUEUED at its target (a
    /// repeated id, or a target that is not finite, changes nothing).
    pub fn on_request(&mut self, m: &TaskRequest) {
        let target = m.target.to_array();
        if self.tasks.contains_key(&m.task_id) || !target.iter().all(|x| x.is_finite()) {
            return;
        }
        let id = self.next_id;
        self.next_id = self.next_id.wrapping_add(1);
        self.tasks.insert(
            m.task_id.clone(),
            TaskView {
                id,
                target,
                status: Status::Queued,
                members: 0,
                revision: 0,
                finished_at: None,
            },
        );
    }

    /// An answer or revision was published.
    pub fn on_assignment(&mut self, a: &Answer, now: f64) {
        let Some(t) = self.tasks.get_mut(&a.task_id) else {
            return;
        };
        let status = match a.status {
            AnswerStatus::Assigned => Status::Assigned,
            AnswerStatus::Infeasible => Status::Infeasible,
            AnswerStatus::Rejected => Status::Rejected,
        };
        // A REJECTED for a used id answers another request, not this task.
        if status == Status::Rejected && t.status != Status::Queued {
            return;
        }
        t.status = status;
        t.members = a.robot_ids.len();
        t.revision = a.revision;
        let finished =
            status == Status::Rejected || (status == Status::Infeasible && a.revision == 0);
        t.finished_at = finished.then_some(now);
    }

    /// A task event: COMPLETED or CANCELLED ends the task's markers.
    pub fn on_event(&mut self, e: &TaskEvent) {
        if matches!(e.event, TaskEvent::COMPLETED | TaskEvent::CANCELLED) {
            self.tasks.remove(&e.task_id);
        }
    }

    /// The picture now, in messages of at most `max_bytes` (markers that
    /// left since the last picture are deleted in it).
    pub fn picture(
        &mut self,
        fleet: &Fleet,
        frame_id: &str,
        now: f64,
        max_bytes: usize,
    ) -> Vec<MarkerArray> {
        self.tasks
            .retain(|_, t| t.finished_at.is_none_or(|at| now - at < FINISHED_VISIBLE_S));
        let header = Header {
            frame_id: frame_id.to_string(),
            ..Header::now()
        };
        let size = self.sphere_size(fleet);
        let mut markers = robot_markers(fleet, &header, size, max_bytes);
        let mut members: HashMap<&str, Vec<[f64; 3]>> = HashMap::new();
        for (_, p, state, task) in fleet.positions() {
            if !task.is_empty() && matches!(state, RobotState::Busy | RobotState::Offline) {
                members.entry(task).or_default().push(p);
            }
        }
        for (task_id, t) in &self.tasks {
            let team = members.get(task_id.as_str()).map_or(&[][..], Vec::as_slice);
            markers.extend(task_markers(task_id, t, team, &header, size));
        }
        let now_shown: HashSet<(&'static str, i32)> =
            markers.iter().map(|m| (ns_key(&m.ns), m.id)).collect();
        let mut gone: Vec<&(&str, i32)> = self.shown.difference(&now_shown).collect();
        gone.sort();
        for (ns, id) in gone {
            markers.push(Marker {
                header: header.clone(),
                ns: (*ns).to_string(),
                id: *id,
                action: Marker::DELETE,
                ..Marker::default()
            });
        }
        self.shown = now_shown;
        pack(markers, max_bytes)
    }

    /// Sphere diameter: 1/150 of the diagonal of the box of robots and
    /// targets (1 when everything is at one point).
    fn sphere_size(&self, fleet: &Fleet) -> f64 {
        let points = fleet
            .positions()
            .map(|(_, p, _, _)| p)
            .chain(self.tasks.values().map(|t| t.target));
        let diag = crate::core::model::extent(points);
        if diag > 0.0 {
            diag / 150.0
        } else {
            1.0
        }
    }
}

fn ns_key(ns: &str) -> &'static str {
    match ns {
        NS_ROBOTS => NS_ROBOTS,
        NS_TARGETS => NS_TARGETS,
        NS_TEAMS => NS_TEAMS,
        _ => NS_LABELS,
    }
}

fn point(p: [f64; 3]) -> Point {
    Point {
        x: p[0],
        y: p[1],
        z: p[2],
    }
}

fn base(header: &Header, ns: &str, id: i32, kind: i32) -> Marker {
    Marker {
        header: header.clone(),
        ns: ns.to_string(),
        id,
        kind,
        action: Marker::ADD,
        ..Marker::default()
    }
}

/// Robots per `SPHERE_LIST` marker so that one marker fits `max_bytes`.
fn robots_per_marker(max_bytes: usize, header: &Header) -> usize {
    let empty = base(header, NS_ROBOTS, 0, Marker::SPHERE_LIST).cdr_size_bound();
    (max_bytes.saturating_sub(empty + 16) / 40).max(1)
}

fn robot_markers(fleet: &Fleet, header: &Header, size: f64, max_bytes: usize) -> Vec<Marker> {
    let per = robots_per_marker(max_bytes, header);
    let mut out: Vec<Marker> = Vec::new();
    for (_, p, state, _) in fleet.positions() {
        if out.last().is_none_or(|m| m.points.len() >= per) {
            let id = i32::try_from(out.len()).unwrap_or(i32::MAX);
            let mut m = base(header, NS_ROBOTS, id, Marker::SPHERE_LIST);
            m.scale = Vector3 {
                x: size,
                y: size,
                z: size,
            };
            m.color = rgb(1.0, 1.0, 1.0);
            out.push(m);
        }
        if let Some(m) = out.last_mut() {
            m.points.push(point(p));
            m.colors.push(state_color(state));
        }
    }
    out
}

fn task_markers(
    task_id: &str,
    t: &TaskView,
    team: &[[f64; 3]],
    header: &Header,
    size: f64,
) -> Vec<Marker> {
    let mut target = base(header, NS_TARGETS, t.id, Marker::CYLINDER);
    target.pose = Pose {
        position: point(t.target),
        ..Pose::default()
    };
    target.scale = Vector3 {
        x: 3.0 * size,
        y: 3.0 * size,
        z: 0.5 * size,
    };
    target.color = t.status.color();
    let mut lines = base(header, NS_TEAMS, t.id, Marker::LINE_LIST);
    lines.scale.x = 0.15 * size;
    lines.color = ColorRGBA {
        a: 0.6,
        ..Status::Assigned.color()
    };
    for p in team {
        lines.points.push(point(*p));
        lines.points.push(point(t.target));
    }
    let mut label = base(header, NS_LABELS, t.id, Marker::TEXT_VIEW_FACING);
    label.pose.position = point([t.target[0], t.target[1], t.target[2] + 3.0 * size]);
    label.scale.z = 2.5 * size;
    label.color = rgb(1.0, 1.0, 1.0);
    label.text = match t.status {
        Status::Assigned | Status::Infeasible if t.revision > 0 => format!(
            "{task_id} {} ({} robots, revision {})",
            t.status.label(),
            t.members,
            t.revision
        ),
        Status::Assigned => format!("{task_id} {} ({} robots)", t.status.label(), t.members),
        _ => format!("{task_id} {}", t.status.label()),
    };
    let mut out = vec![target, label];
    // An empty LINE_LIST is not drawn; it is sent (and so deleted when the
    // task goes) only when there is a team.
    if !lines.points.is_empty() {
        out.push(lines);
    }
    out
}

/// Cuts `markers` (in order) into arrays of at most `max_bytes` each.
fn pack(markers: Vec<Marker>, max_bytes: usize) -> Vec<MarkerArray> {
    const ARRAY_OVERHEAD: usize = 8;
    let mut out: Vec<MarkerArray> = Vec::new();
    let mut used = usize::MAX;
    for m in markers {
        let n = m.cdr_size_bound();
        if used.saturating_add(n) > max_bytes {
            out.push(MarkerArray::default());
            used = ARRAY_OVERHEAD;
        }
        used += n;
        if let Some(a) = out.last_mut() {
            a.markers.push(m);
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::core::fleet::{Capabilities, Fleet};

    fn fleet(n: usize) -> Fleet {
        let mut f = Fleet::new(5.0);
        for i in 0..n {
            let id = format!("r{i:05}");
            let caps = Capabilities {
                robot_id: id.clone(),
                sensing: vec![1.0],
                actuating: vec![1.0],
                speed: 1.0,
                cost: 1.0,
            };
            let _ = f.update_capabilities(caps, 0.0);
            let _ = f.update_battery(id.clone(), 1.0, 0.0);
            let _ = f.update_pose(id, [i as f64, (i % 100) as f64, 0.0], 0.0);
        }
        f
    }

    fn request(id: &str, target: [f64; 3]) -> TaskRequest {
        TaskRequest {
            task_id: id.into(),
            target: point(target),
            ..TaskRequest::default()
        }
    }

    fn answer(id: &str, status: AnswerStatus, members: &[&str], revision: u32) -> Answer {
        Answer {
            task_id: id.into(),
            status,
            robot_ids: members.iter().map(|s| s.to_string()).collect(),
            subtasks: vec![Default::default()],
            revision,
            ..Answer::default()
        }
    }

    fn all(arrays: &[MarkerArray]) -> Vec<&Marker> {
        arrays.iter().flat_map(|a| a.markers.iter()).collect()
    }

    #[test]
    fn every_robot_once_and_no_message_over_the_limit() {
        let f = fleet(10_000);
        let mut s = Scene::new();
        let arrays = s.picture(&f, "map", 0.0, MAX_MESSAGE_BYTES);
        assert!(arrays.len() >= 6, "{} messages", arrays.len());
        for a in &arrays {
            let bytes: usize = a.markers.iter().map(Marker::cdr_size_bound).sum::<usize>() + 8;
            assert!(bytes <= MAX_MESSAGE_BYTES, "{bytes} bytes");
        }
        let robots: Vec<&Marker> = all(&arrays)
            .into_iter()
            .filter(|m| m.ns == NS_ROBOTS)
            .collect();
        let points: usize = robots.iter().map(|m| m.points.len()).sum();
        assert_eq!(points, 10_000);
        assert!(robots.iter().all(|m| m.points.len() == m.colors.len()));
        assert!(all(&arrays).iter().all(|m| m.header.frame_id == "map"));
        let mut xs: Vec<i64> = robots
            .iter()
            .flat_map(|m| m.points.iter().map(|p| p.x as i64))
            .collect();
        xs.sort();
        assert_eq!(xs, (0..10_000).collect::<Vec<i64>>());
    }

    #[test]
    fn tasks_show_their_status_team_and_go_away() {
        let mut f = fleet(10);
        let mut s = Scene::new();
        s.on_request(&request("t1", [50.0, 50.0, 0.0]));
        let a = all(&s.picture(&f, "map", 0.0, MAX_MESSAGE_BYTES))
            .into_iter()
            .cloned()
            .collect::<Vec<_>>();
        let label = a.iter().find(|m| m.ns == NS_LABELS).map(|m| m.text.clone());
        assert_eq!(label.as_deref(), Some("t1 QUEUED"));
        let ids = vec!["r00001".to_string(), "r00002".to_string()];
        let _ = f.lock(&ids, "t1");
        let _ = f.assign("t1", &ids);
        s.on_assignment(
            &answer("t1", AnswerStatus::Assigned, &["r00001", "r00002"], 0),
            0.5,
        );
        let arrays = s.picture(&f, "map", 1.0, MAX_MESSAGE_BYTES);
        let ms = all(&arrays);
        let team = ms
            .iter()
            .find(|m| m.ns == NS_TEAMS)
            .expect("a team line list");
        assert_eq!(team.points.len(), 4);
        let label = ms.iter().find(|m| m.ns == NS_LABELS).expect("a label");
        assert_eq!(label.text, "t1 ASSIGNED (2 robots)");
        let busy = ms
            .iter()
            .filter(|m| m.ns == NS_ROBOTS)
            .flat_map(|m| m.colors.iter())
            .filter(|c| **c == state_color(RobotState::Busy))
            .count();
        assert_eq!(busy, 2);
        // A REJECTED for the same id (another request) changes nothing: the
        // same label and team line, no deletion.
        s.on_assignment(&answer("t1", AnswerStatus::Rejected, &[], 0), 1.5);
        let arrays = s.picture(&f, "map", 1.6, MAX_MESSAGE_BYTES);
        let ms = all(&arrays);
        let label = ms.iter().find(|m| m.ns == NS_LABELS).expect("a label");
        assert_eq!(label.text, "t1 ASSIGNED (2 robots)");
        let team = ms
            .iter()
            .find(|m| m.ns == NS_TEAMS)
            .expect("a team line list");
        assert_eq!(team.points.len(), 4);
        assert!(ms.iter().all(|m| m.action == Marker::ADD));
        assert_eq!(s.task_count(), 1);
        s.on_event(&TaskEvent {
            task_id: "t1".into(),
            event: TaskEvent::COMPLETED,
            ..TaskEvent::default()
        });
        let _ = f.release("t1", None, "completed");
        let arrays = s.picture(&f, "map", 2.0, MAX_MESSAGE_BYTES);
        let deleted: Vec<(String, i32)> = all(&arrays)
            .iter()
            .filter(|m| m.action == Marker::DELETE)
            .map(|m| (m.ns.clone(), m.id))
            .collect();
        assert_eq!(deleted.len(), 3, "{deleted:?}");
        assert_eq!(s.task_count(), 0);
        // Deleted once only.
        let arrays = s.picture(&f, "map", 3.0, MAX_MESSAGE_BYTES);
        assert!(all(&arrays).iter().all(|m| m.action == Marker::ADD));
    }

    #[test]
    fn rejected_tasks_expire_and_bad_targets_are_not_drawn() {
        let f = fleet(3);
        let mut s = Scene::new();
        s.on_request(&request("bad", [f64::NAN, 0.0, 0.0]));
        assert_eq!(s.task_count(), 0);
        s.on_request(&request("t2", [1.0, 2.0, 0.0]));
        s.on_assignment(&answer("t2", AnswerStatus::Rejected, &[], 0), 0.0);
        let _ = s.picture(&f, "map", FINISHED_VISIBLE_S - 1.0, MAX_MESSAGE_BYTES);
        assert_eq!(s.task_count(), 1);
        let _ = s.picture(&f, "map", FINISHED_VISIBLE_S + 0.1, MAX_MESSAGE_BYTES);
        assert_eq!(s.task_count(), 0);
    }
}
