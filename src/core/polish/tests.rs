use super::cover::Covers;
use super::*;
use crate::core::exact::cases::task_of;
use crate::core::extreme_seeds::quick;
use crate::core::generate::generate;
use crate::core::model::{Coverage, Robot, SubTask, Task};
use crate::core::pareto::weakly_dominates;
use crate::core::problem::{filter_robots, FeasibilityWeights};
use rand::{Rng, SeedableRng};
use std::time::Instant;

fn problem(robots: usize, seed: u64, coverage: Coverage) -> Problem {
    let mut s = generate(robots, seed, 3);
    s.task.coverage = coverage;
    let c = filter_robots(&s.robots, s.task.min_battery);
    Problem::new(&s.robots, &c, &s.task, FeasibilityWeights::default())
}

/// A robot with `sensing` over three kinds, no actuating, at `distance`.
fn robot(id: &str, sensing: [f64; 3], cost: f64, distance: f64) -> Robot {
    Robot {
        id: id.into(),
        sensing: sensing.to_vec(),
        actuating: vec![0.0, 0.0],
        battery: 1.0,
        speed: 1.0,
        cost,
        position: [distance, 0.0, 0.0],
    }
}

/// A task of the given sub-tasks' sensing needs.
fn task(subtasks: &[[f64; 3]], coverage: Coverage) -> Task {
    let subtasks = subtasks.iter().enumerate().map(|(k, s)| SubTask {
        name: format!("s{k}"),
        sensing: s.to_vec(),
        actuating: vec![0.0, 0.0],
    });
    let mut task = task_of(subtasks.collect(), Vec::new(), coverage);
    task.max_robots = 10;
    task
}

/// The problem of `robots` (all of them candidates) and `task`.
fn hand(robots: &[Robot], task: &Task) -> Problem {
    let ids: Vec<usize> = (0..robots.len()).collect();
    Problem::new(robots, &ids, task, FeasibilityWeights::default())
}

/// Sub-task 0 needs 2 of kind 0, sub-task 1 2 of kind 1; x (kind 0, cost 10),
/// y (both kinds, cost 4) and z (kind 1, cost 5), all at 10.
fn x_y_z() -> Problem {
    let robots = [
        robot("x", [2.0, 0.0, 0.0], 10.0, 10.0),
        robot("y", [2.0, 2.0, 0.0], 4.0, 10.0),
        robot("z", [0.0, 2.0, 0.0], 5.0, 10.0),
    ];
    hand(
        &robots,
        &task(&[[2.0, 0.0, 0.0], [0.0, 2.0, 0.0]], Coverage::Subtasks),
    )
}

fn archive_of(p: &Problem, start: &[u32], teams: &[u16]) -> Archive {
    let mut archive = Archive::new();
    let eval = p.evaluate(start, &mut Scratch::default());
    assert!(eval.feasible);
    archive.offer_with_teams(start, &eval, teams);
    archive
}

fn member_sets(archive: &Archive) -> Vec<Vec<u32>> {
    let mut sets: Vec<Vec<u32>> = archive
        .entries()
        .iter()
        .map(|e| e.members.clone())
        .collect();
    sets.sort();
    sets
}

/// r0 + r1 drops r1, swaps r0 for the cheaper r2 (same time), then moves
/// earlier to r3: the repository ends with {r2} and {r3}.
#[test]
fn a_coalition_drops_swaps_and_moves_earlier() {
    let robots = [
        robot("r0", [2.0, 0.0, 0.0], 10.0, 10.0),
        robot("r1", [1.0, 0.0, 0.0], 1.0, 10.0),
        robot("r2", [2.0, 0.0, 0.0], 3.0, 10.0),
        robot("r3", [2.0, 0.0, 0.0], 5.0, 5.0),
    ];
    let task = task(&[[2.0, 0.0, 0.0]], Coverage::Task);
    let p = hand(&robots, &task);
    let mut archive = archive_of(&p, &[0, 1], &[]);
    let mut late = archive.clone();
    assert_eq!(
        polish(&p, &mut late, Some(Instant::now()), None),
        0,
        "past the deadline"
    );
    assert_eq!(member_sets(&late), vec![vec![0, 1]]);
    assert_eq!(polish(&p, &mut archive, None, None), 2);
    assert_eq!(member_sets(&archive), vec![vec![2], vec![3]]);
}

/// Sub-task 0 needs kind 0, sub-task 1 kind 1. x (kind 0, cost 10) staffs
/// 0 and y (both kinds, cost 4) staffs 1; z (kind 1, cost 5) outside. No
/// move keeping the teams applies (z cannot replace x in team 0, nor y more
/// cheaply in team 1), but x for z with y moved to team 0 saves 5.
#[test]
fn a_swap_that_needs_new_teams_is_taken_in_the_second_pass() {
    let p = x_y_z();
    let ctx = Context::new(&p, None, None);
    let mut archive = archive_of(&p, &[0, 1], &[0, 1]);
    assert_eq!(ctx.pass(&mut archive, false), 0, "pass 1 keeps the teams");
    assert_eq!(member_sets(&archive), vec![vec![0, 1]]);
    assert_eq!(ctx.pass(&mut archive, true), 1);
    assert_eq!(member_sets(&archive), vec![vec![1, 2]]);
    let e = &archive.entries()[0];
    assert_eq!(e.teams, vec![0, 1], "y staffs sub-task 0, z sub-task 1");
    assert!((e.eval.point[1] - 9.0).abs() < 1e-9);
}

/// Team 0 needs kinds 0 and 1 (2 each): x1 (kind 0) and x2 (kind 1) cost 10;
/// u and v (1 of each) cost 4 together. No single swap covers the team (u
/// for x1 leaves kind 0 short), re-staffing the team does; y keeps team 1.
#[test]
fn a_team_is_restaffed_by_a_cheaper_cover() {
    let robots = [
        robot("x1", [2.0, 0.0, 0.0], 5.0, 10.0),
        robot("x2", [0.0, 2.0, 0.0], 5.0, 10.0),
        robot("y", [0.0, 0.0, 1.0], 1.0, 10.0),
        robot("u", [1.0, 1.0, 0.0], 2.0, 10.0),
        robot("v", [1.0, 1.0, 0.0], 2.0, 10.0),
    ];
    let task = task(&[[2.0, 2.0, 0.0], [0.0, 0.0, 1.0]], Coverage::Subtasks);
    let p = hand(&robots, &task);
    let ctx = Context::new(&p, None, None);
    let mut archive = archive_of(&p, &[0, 1, 2], &[0, 0, 1]);
    assert_eq!(
        ctx.pass(&mut archive, false) + ctx.pass(&mut archive, true),
        0
    );
    assert_eq!(reteam::reteam(&ctx, &mut archive), 1);
    assert_eq!(member_sets(&archive), vec![vec![2, 3, 4]]);
    assert!((archive.entries()[0].eval.point[1] - 5.0).abs() < 1e-9);
}

/// As in the second pass's case, x (kind 0, cost 10) staffs sub-task 0 and y
/// (both kinds, cost 4) sub-task 1; z (kind 1, cost 5) is outside. Neither
/// team alone has a cheaper cover (team 0 may not take y, z costs more than
/// y); the two together do: y for sub-task 0 and z for sub-task 1, 9 for 14.
#[test]
fn two_teams_are_restaffed_together() {
    let p = x_y_z();
    let ctx = Context::new(&p, None, None);
    let mut archive = archive_of(&p, &[0, 1], &[0, 1]);
    assert_eq!(reteam::reteam(&ctx, &mut archive), 1);
    assert_eq!(member_sets(&archive), vec![vec![1, 2]]);
    assert_eq!(archive.entries()[0].teams, vec![0, 1]);
    assert!((archive.entries()[0].eval.point[1] - 9.0).abs() < 1e-9);
}

/// x (kind 0, cost 10) staffs sub-task 0 and y (kind 1) sub-task 1 at time
/// 1; z (kind 0, cost 2) arrives at 5 and w (kind 0, cost 1) at 9. Pass 4
/// walks the staircase: {y, z} at 5 for 3, then {y, w} at 9 for 2, each a
/// new point beside the start.
#[test]
fn the_moves_later_walk_the_time_cost_staircase() {
    let robots = [
        robot("x", [2.0, 0.0, 0.0], 10.0, 1.0),
        robot("y", [0.0, 2.0, 0.0], 1.0, 1.0),
        robot("z", [2.0, 0.0, 0.0], 2.0, 5.0),
        robot("w", [2.0, 0.0, 0.0], 1.0, 9.0),
    ];
    let task = task(&[[2.0, 0.0, 0.0], [0.0, 2.0, 0.0]], Coverage::Subtasks);
    let p = hand(&robots, &task);
    let ctx = Context::new(&p, None, None);
    let mut archive = archive_of(&p, &[0, 1], &[0, 1]);
    assert_eq!(ctx.delays(&mut archive), 2);
    assert_eq!(
        member_sets(&archive),
        vec![vec![0, 1], vec![1, 2], vec![1, 3]]
    );
    let mut points: Vec<[f64; 2]> = archive
        .entries()
        .iter()
        .map(|e| [e.eval.point[0], e.eval.point[1]])
        .collect();
    points.sort_by(|a, b| a[0].total_cmp(&b[0]));
    assert_eq!(points, vec![[1.0, 11.0], [5.0, 3.0], [9.0, 2.0]]);
}

/// The cover searches equal enumeration of every set of at most `most`
/// candidates on random pools (costs and rows drawn, ties included): the
/// cheapest cover, and the fewest members with the cheapest of those.
#[test]
fn the_cover_searches_find_the_cheapest_and_the_fewest_cover() {
    let mut rng = rand_pcg::Pcg64::seed_from_u64(7);
    let mut found = 0;
    for case in 0..300 {
        let n = rng.gen_range(3..9);
        let robots: Vec<Robot> = (0..n)
            .map(|i| {
                let s = [0, 1, 2].map(|_| f64::from(rng.gen_range(0..3u8)));
                let cost = f64::from(rng.gen_range(1..6u8));
                robot(&format!("r{i}"), s, cost, 10.0)
            })
            .collect();
        let need = [0, 1, 2].map(|_| f64::from(rng.gen_range(0..4u8)));
        let task = task(&[need, [0.0, 0.0, 0.0]], Coverage::Task);
        let ids: Vec<usize> = (0..n).collect();
        let p = hand(&robots, &task);
        let columns = p.ext_positive().to_vec();
        if columns.is_empty() {
            continue;
        }
        let most = rng.gen_range(1..4);
        let covers = Covers::new(&p, &ids, &columns, p.ext_requirement(), most);
        let got = covers.cheapest(most, f64::INFINITY, None);
        let mut best: Option<f64> = None;
        let mut best_fewest: Option<(usize, f64)> = None;
        let mut by_size: Vec<Option<f64>> = vec![None; most + 1];
        for mask in 1u32..(1 << n) {
            if mask.count_ones() as usize > most {
                continue;
            }
            let set: Vec<usize> = (0..n).filter(|&i| mask & (1 << i) != 0).collect();
            let covers = columns.iter().all(|&k| {
                let sum: f64 = set.iter().map(|&i| p.ext_row(i)[k]).sum();
                sum >= p.ext_requirement()[k] - CAP_TOL
            });
            let cost: f64 = set.iter().map(|&i| p.cost_of(i)).sum();
            if covers && best.is_none_or(|b| cost < b) {
                best = Some(cost);
            }
            if covers && by_size[set.len()].is_none_or(|b| cost < b) {
                by_size[set.len()] = Some(cost);
            }
            let k = (set.len(), cost);
            if covers && best_fewest.is_none_or(|b| k.0 < b.0 || (k.0 == b.0 && k.1 < b.1)) {
                best_fewest = Some(k);
            }
        }
        let got_cost = got.as_ref().map(|g| g.0);
        assert_eq!(got_cost, best, "case {case}");
        // Every entry of the table: the cheapest by at most s members.
        let table = covers.table(most, f64::INFINITY, None);
        for (s, entry) in table.iter().enumerate() {
            let want = by_size[..=s].iter().flatten().copied().reduce(f64::min);
            assert_eq!(
                entry.as_ref().map(|e| e.0),
                want,
                "case {case}: at most {s}"
            );
        }
        // The fewest members, then the cheapest of those.
        let fewest = covers.fewest(most, None);
        let key = |set: &[u32]| {
            let cost: f64 = set.iter().map(|&i| p.cost_of(i as usize)).sum();
            (set.len(), cost)
        };
        let got_key = fewest.map(|(_, set)| key(&set));
        assert_eq!(got_key, best_fewest, "case {case}: fewest");
        if let Some((cost, set)) = got {
            found += 1;
            assert!(set.len() <= most);
            let sum: f64 = set.iter().map(|&i| p.cost_of(i as usize)).sum();
            assert!(
                (sum - cost).abs() < 1e-9,
                "case {case}: the set costs what is said"
            );
        }
    }
    assert!(found > 100, "too few coverable cases: {found}");
}

/// Sub-task 0 needs 2 of kind 0, sub-task 1 2 of kind 1. The fastest
/// coalition is a, b (kind 0, 1 each) and c (kind 1) at time 1; s (kind 0,
/// 2) arrives at 5 and the cheaper s2 at 9. The repository holds the fastest
/// coalition only: pass 0 adds the first arrival of two members, {c, s}, and
/// not the later {c, s2}.
#[test]
fn the_ladder_adds_the_first_arrival_of_fewer_members() {
    let robots = [
        robot("a", [1.0, 0.0, 0.0], 1.0, 1.0),
        robot("b", [1.0, 0.0, 0.0], 1.0, 1.0),
        robot("c", [0.0, 2.0, 0.0], 1.0, 1.0),
        robot("s", [2.0, 0.0, 0.0], 5.0, 5.0),
        robot("s2", [2.0, 0.0, 0.0], 1.0, 9.0),
    ];
    let task = task(&[[2.0, 0.0, 0.0], [0.0, 2.0, 0.0]], Coverage::Subtasks);
    let p = hand(&robots, &task);
    let ctx = Context::new(&p, None, None);
    let mut archive = archive_of(&p, &[0, 1, 2], &[0, 0, 1]);
    assert_eq!(ladder::ladder(&ctx, &mut archive), 1);
    assert_eq!(member_sets(&archive), vec![vec![0, 1, 2], vec![2, 3]]);
    let corner = archive.entries().iter().find(|e| e.members.len() == 2);
    assert_eq!(corner.map(|e| e.eval.point[0]), Some(5.0));
}

/// Every coalition the repository holds after the passes is feasible (its
/// teams verified), every start is weakly dominated by the repository
/// afterwards, and some start of these scenarios is strictly dominated (the
/// moves improved it).
#[test]
fn moves_keep_coalitions_feasible_and_dominate_their_starts() {
    for coverage in [Coverage::Task, Coverage::Subtasks] {
        let (mut offered, mut improved, mut held) = (0, 0, 0);
        for seed in 1..=3 {
            let p = problem(300, seed, coverage);
            let mut archive = Archive::new();
            let starts = quick(&p);
            let mut scratch = Scratch::default();
            for s in &starts {
                let eval = p.evaluate(&s.members, &mut scratch);
                assert!(eval.feasible);
                archive.offer_with_teams(&s.members, &eval, &s.teams);
            }
            assert!(!starts.is_empty(), "{coverage:?} seed {seed}: no start");
            offered += polish(&p, &mut archive, None, None);
            for e in archive.entries() {
                held += 1;
                assert!(
                    p.evaluate(&e.members, &mut scratch).feasible,
                    "{coverage:?}"
                );
                if let Some(rules) = p.team_rules() {
                    assert!(rules.verify(&p, &e.members, &e.teams, scratch.teams_mut()));
                }
            }
            for s in &starts {
                let start = p.objectives(&s.members);
                assert!(
                    archive
                        .entries()
                        .iter()
                        .any(|e| weakly_dominates(&e.eval.point, &start)),
                    "{coverage:?} seed {seed}: a start lost"
                );
                let better = |p: &[f64; 3]| weakly_dominates(p, &start) && *p != start;
                improved += usize::from(archive.entries().iter().any(|e| better(&e.eval.point)));
            }
        }
        assert!(held > 0, "{coverage:?}: an empty repository");
        assert!(offered > 0, "{coverage:?}: no move applied");
        assert!(improved > 0, "{coverage:?}: no start improved");
    }
}
