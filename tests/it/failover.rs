//! The hot standby at the application layer's API, without DDS: a follower
//! fed the active's journal records holds the active's state, and a takeover
//! answers what the old active had not, once, without reusing its members.
use crate::support::answers;
use coalition::app::interface::{Constraint, Need};
use coalition::app::*;
use coalition::core::fleet::Capabilities;
use std::collections::HashSet;

fn params() -> Params {
    Params {
        population: 20,
        iterations: 10,
        plan_together: false,
        planning_window_s: 0.0,
        ..Params::default()
    }
}

/// The same 12 robots told to `apps` (one unit of sensing and actuating
/// kind 0 each, at x = i).
fn robots(apps: &mut [&mut App]) {
    for i in 0..12 {
        let id = format!("r{i:02}");
        let updates = [
            RobotUpdate::Capabilities(Capabilities {
                robot_id: id.clone(),
                sensing: vec![1.0],
                actuating: vec![1.0],
                speed: 1.0,
                cost: 1.0 + i as f64,
            }),
            RobotUpdate::Battery {
                robot_id: id.clone(),
                percentage: 0.9,
            },
            RobotUpdate::Pose {
                robot_id: id.clone(),
                position: [i as f64, 0.0, 0.0],
            },
        ];
        for a in apps.iter_mut() {
            for u in &updates {
                a.robot(u.clone(), 0.0);
            }
        }
    }
}

fn request(id: &str, need: f64) -> Request {
    Request {
        task_id: id.into(),
        target: [0.0, 0.0, 0.0],
        subtasks: vec![Need {
            name: "s".into(),
            sensing: vec![need],
            actuating: vec![0.0],
        }],
        locational_constraints: vec![Constraint::default()],
        min_battery: -1.0,
        ..Request::default()
    }
}

/// Runs every solve handed out until none is left.
fn drive(c: &mut App, now: f64, out: &mut Vec<Output>) {
    let p = params();
    loop {
        let mut work = Vec::new();
        c.start_work(&p, now, out, |w| work.push(w));
        if work.is_empty() {
            return;
        }
        for w in work {
            c.done(w.run(), out);
        }
    }
}

fn new_pair() -> (App, App) {
    let mut active = App::new(&params());
    active.enable_journal();
    let mut standby = App::new(&params());
    standby.enable_journal();
    standby.start_following();
    robots(&mut [&mut active, &mut standby]);
    (active, standby)
}

/// The records as the wire carries them (JSON lines), in batches of three
/// delivered last batch first: the follower must put them in order.
fn deliver(records: &[Record], standby: &mut App, f: &mut Follower, now: f64) {
    let lines: Vec<(u64, String)> = records
        .iter()
        .map(|r| (r.seq(), r.to_line().unwrap()))
        .collect();
    let mut batches: Vec<(u64, Vec<String>)> = Vec::new();
    let mut after = f.applied();
    for chunk in lines.chunks(3) {
        batches.push((after, chunk.iter().map(|(_, l)| l.clone()).collect()));
        after = chunk.last().unwrap().0;
    }
    assert!(batches.len() > 1, "the test delivers out of order");
    batches.reverse();
    for (after, batch) in batches {
        let ready = f.offer(after, &batch, now);
        standby.follow(ready, f, now);
    }
    assert_eq!(f.applied(), records.last().map_or(0, Record::seq));
}

#[test]
fn a_follower_fed_the_actives_records_holds_its_state() {
    let (mut active, mut standby) = new_pair();
    let mut f = Follower::new();
    let mut out = Vec::new();
    for (i, need) in [2.0, 3.0, 1.0, 40.0].into_iter().enumerate() {
        out.extend(active.request(request(&format!("t{i}"), need)));
    }
    drive(&mut active, 1.0, &mut out);
    let t0 = active.stored_answer("t0").unwrap().robot_ids.clone();
    // a member fails: the repair revises t0; t2 completes
    let failed = Event {
        task_id: "t0".into(),
        kind: EventKind::Failed,
        robot_ids: vec![t0[0].clone()],
    };
    active.event(failed, &mut out);
    active.tick(2.0, &mut out);
    let done = Event {
        task_id: "t2".into(),
        kind: EventKind::Completed,
        robot_ids: vec![],
    };
    active.event(done, &mut out);
    out.extend(active.request(request("t4", 1.0)));
    let records = active.take_records();
    assert!(
        records.iter().any(|r| matches!(r, Record::Revision { .. })),
        "the repair happened"
    );
    deliver(&records, &mut standby, &mut f, 2.0);
    assert_eq!(
        standby.snapshot(),
        active.snapshot(),
        "every robot's state and task"
    );
    for t in ["t0", "t1", "t2", "t3", "t4"] {
        assert_eq!(standby.stored_answer(t), active.stored_answer(t), "{t}");
    }
    assert_eq!(standby.stored_answer("t0").unwrap().revision, 1);
    assert_eq!(
        standby.status(),
        active.status(),
        "counts, the queued t4 included"
    );
    assert_eq!(standby.unrepaired(), active.unrepaired());
    // following journals, publishes and solves nothing
    let mut none = Vec::new();
    standby.tick(2.5, &mut none);
    drive(&mut standby, 2.5, &mut none);
    assert!(answers(&none).is_empty());
    assert!(standby.take_records().is_empty());
}

#[test]
fn a_takeover_answers_what_the_old_active_had_not_once_and_keeps_its_members() {
    let (mut active, mut standby) = new_pair();
    let mut f = Follower::new();
    let mut out = Vec::new();
    // the standby hears every request on the topic too
    let sent = [("t0", 2.0), ("t1", 2.0), ("t2", 2.0)];
    for (id, need) in sent {
        out.extend(active.request(request(id, need)));
        f.heard_request(request(id, need), 0.5);
    }
    // t0 and t1 are answered; the active dies with t2 journaled, unanswered
    let mut p = params();
    p.concurrent_solves = 1;
    for _ in 0..2 {
        let mut work = Vec::new();
        active.start_work(&p, 1.0, &mut out, |w| work.push(w));
        for w in work {
            active.done(w.run(), &mut out);
        }
    }
    let old: Vec<Answer> = answers(&out);
    assert_eq!(old.len(), 2, "{old:?}");
    deliver(&active.take_records(), &mut standby, &mut f, 1.0);
    // t3 reached the standby only: the old active never journaled it
    f.heard_request(request("t3", 2.0), 1.1);
    let mut after = Vec::new();
    let again = standby.take_over(&mut f, 1.2, &mut after);
    let ids: Vec<&str> = again.iter().map(|a| a.task_id.as_str()).collect();
    assert!(ids.contains(&"t0") && ids.contains(&"t1"), "{ids:?}");
    for a in &again {
        let before = old.iter().find(|o| o.task_id == a.task_id).unwrap();
        assert_eq!(a, before, "published again as it was");
    }
    drive(&mut standby, 1.3, &mut after);
    let new = answers(&after);
    let ids: Vec<&str> = new.iter().map(|a| a.task_id.as_str()).collect();
    assert_eq!(ids, ["t2", "t3"], "each unanswered request once, in order");
    let taken: HashSet<&String> = old.iter().flat_map(|a| &a.robot_ids).collect();
    for a in &new {
        assert_eq!(a.status, Status::Assigned, "{}", a.reason);
        assert!(
            a.robot_ids.iter().all(|r| !taken.contains(r)),
            "{a:?} reuses {taken:?}"
        );
    }
    // the new active journals on from the old one's sequence
    let records = standby.take_records();
    assert!(records.first().unwrap().seq() > f.applied());
}
