//! The front's interior against the oracle's whole Pareto front
//! (`oracle/front.rs`: the epsilon-constraint method over the oracle's 0-1
//! program, sharing no code with the solve, its exact module or the
//! staircases), itself checked against brute force on small fleets: the
//! default solve's front is that front, vector for vector, in both coverage
//! modes; the staircases the solve seeds are points of it, complete count by
//! count; in coverage `subtasks` the time staircase is the oracle's cheapest
//! coalition by each time, step for step (save one step pinned below).
use crate::oracle::front::{dominates, front, same, time_cost_staircase, vector, Front, Step};
use crate::oracle::Model;
use coalition::core::generate::generate;
use coalition::core::interior::{staircase_seeds, team_staircase_seeds};
use coalition::core::model::{Coverage, Scenario};
use coalition::core::problem::{filter_robots, FeasibilityWeights, Problem};
use coalition::core::solve::{solve, CoalitionSummary, SolverConfig};

fn scenario(robots: usize, seed: u64, coverage: Coverage) -> Scenario {
    let mut sc = generate(robots, seed, 3);
    sc.task.coverage = coverage;
    sc
}

/// The oracle's front, each point's certificate checked here: its cost is
/// at least its program's relaxation bound (its coalition passed the model
/// check inside the oracle).
fn oracle_front(model: &Model, case: &str) -> Front {
    let f = front(model);
    eprintln!(
        "{case}: oracle front {} points, {} counts, {} programs, {} nodes",
        f.points.len(),
        f.counts,
        f.programs,
        f.nodes
    );
    for p in &f.points {
        assert!(
            p.cost >= p.lower_bound - 1e-6,
            "{case}: {:?} below its certificate {}",
            p.point(),
            p.lower_bound
        );
    }
    f
}

/// A front coalition as teams of robot indices, after the model check; its
/// vector from the model, checked against the one the solve reports.
fn checked(model: &Model, c: &CoalitionSummary, case: &str) -> [f64; 3] {
    let teams = match model.task.coverage {
        Coverage::Task => vec![model.index(&c.robots)],
        Coverage::Subtasks => c.subtasks.iter().map(|s| model.index(&s.robots)).collect(),
    };
    if let Err(e) = model.check(&teams) {
        panic!("{case}: {:?} fails the model check: {e}", c.point());
    }
    let v = vector(model, &teams);
    let reported = [c.time, c.cost, c.robot_count as f64];
    assert!(
        same(&v, &reported),
        "{case}: reported {reported:?}, is {v:?}"
    );
    v
}

/// The default solve's front is the oracle's: every vector on it is one of
/// the oracle's Pareto-optimal vectors (so nothing on it is dominated) and
/// every one of those is on it.
fn assert_the_whole_front(robots: usize, coverage: Coverage) {
    for seed in 1..=3 {
        let sc = scenario(robots, seed, coverage);
        let model = Model::new(&sc.robots, &sc.task);
        let case = format!("{robots} robots, {coverage:?}, seed {seed}");
        let oracle = oracle_front(&model, &case);
        assert!(
            oracle.points.len() >= 10,
            "{case}: a front too small to say much"
        );
        let out = solve(&sc.robots, &sc.task, &SolverConfig::default());
        let got: Vec<[f64; 3]> = out
            .front
            .iter()
            .map(|c| checked(&model, c, &case))
            .collect();
        for v in &got {
            assert!(
                oracle.points.iter().any(|p| same(&p.point(), v)),
                "{case}: {v:?} is not Pareto-optimal"
            );
        }
        for p in &oracle.points {
            assert!(
                got.iter().any(|v| same(&p.point(), v)),
                "{case}: {:?} missing",
                p.point()
            );
        }
    }
}

/// Coverage `task`, 400 robots (the staircases make the front exact there).
#[test]
fn the_scaled_solve_holds_the_whole_front() {
    assert_the_whole_front(400, Coverage::Task);
}

/// Coverage `subtasks`, 300 robots: the time staircase, the search and the
/// moves on the front give the whole front on these seeds (measured; the
/// docs' hypervolume shares are over more seeds).
#[test]
fn the_scaled_solve_holds_the_whole_front_in_subtasks() {
    assert_the_whole_front(300, Coverage::Subtasks);
}

/// Candidate indices of the problem (as the seeds hold them) for robot
/// indices.
fn candidate_indices(problem: &Problem, robots: &[usize]) -> Vec<u32> {
    let mut out: Vec<u32> = robots
        .iter()
        .map(|&r| {
            let i = (0..problem.len()).find(|&i| problem.source_index(i) == r);
            i.expect("a candidate") as u32
        })
        .collect();
    out.sort_unstable();
    out
}

/// The staircases the solve seeds, run from the oracle's smallest and
/// fastest coalitions: every seed is a point of the oracle's front, and
/// every count the passes went beyond is complete (its seeds are the
/// front's points of that count).
#[test]
fn the_staircase_seeds_are_the_front_count_by_count() {
    use coalition::core::extreme_seeds::Seeded;
    for seed in 1..=3 {
        let sc = scenario(400, seed, Coverage::Task);
        let model = Model::new(&sc.robots, &sc.task);
        let case = format!("seed {seed}");
        let oracle = oracle_front(&model, &case);
        let cands = filter_robots(&sc.robots, sc.task.min_battery);
        let problem = Problem::new(&sc.robots, &cands, &sc.task, FeasibilityWeights::default());
        let as_seed = |p: &Step, what| Seeded {
            members: candidate_indices(&problem, &p.teams.concat()),
            teams: Vec::new(),
            what,
            proven: true,
        };
        let smallest = oracle
            .points
            .iter()
            .min_by_key(|p| p.count)
            .expect("a point");
        let fastest = &oracle.points[0];
        let seeds = [as_seed(smallest, "smallest"), as_seed(fastest, "fastest")];
        let got: Vec<[f64; 3]> = staircase_seeds(&problem, &seeds, None)
            .iter()
            .map(|s| {
                let robots: Vec<usize> = s
                    .members
                    .iter()
                    .map(|&i| problem.source_index(i as usize))
                    .collect();
                let teams = [robots];
                model
                    .check(&teams)
                    .unwrap_or_else(|e| panic!("{case}: a seed fails: {e}"));
                vector(&model, &teams)
            })
            .collect();
        eprintln!("{case}: {} staircase seeds", got.len());
        for v in &got {
            assert!(
                oracle.points.iter().any(|p| same(&p.point(), v)),
                "{case}: seed {v:?} is not Pareto-optimal"
            );
        }
        let reached = got.iter().map(|v| v[2] as usize).max().expect("seeds");
        let done: Vec<_> = oracle.points.iter().filter(|p| p.count < reached).collect();
        assert!(!done.is_empty(), "{case}: no count complete");
        for p in done {
            assert!(
                got.iter().any(|v| same(&p.point(), v)),
                "{case}: {:?} missing below {reached} members",
                p.point()
            );
        }
    }
}

/// Steps of the time staircase that are not the least cost by their time:
/// (seed, time, the step's cost, the least cost). At seed 3 the team-by-team
/// search before 107.309 s stops at its node limit (`teamwise::NODES`) with
/// a dearer coalition, which the staircase keeps as a step (its next step
/// is then both sooner and cheaper). A fix of that search makes this test
/// fail: the entry goes then.
const NOT_LEAST: &[(u64, f64, f64, f64)] = &[(3, 103.19612048734652, 33.89, 30.01)];

/// Coverage `subtasks` (300 robots): every step of the time staircase the
/// solve seeds staffs its sub-tasks (the model check), and the steps are
/// the oracle's least cost by each time (count free), step for step, save
/// [`NOT_LEAST`].
#[test]
fn the_team_staircase_is_the_least_cost_by_each_time() {
    let mut not_least = 0;
    for seed in 1..=3 {
        let sc = scenario(300, seed, Coverage::Subtasks);
        let model = Model::new(&sc.robots, &sc.task);
        let case = format!("seed {seed}");
        let least = time_cost_pareto(time_cost_staircase(&model).iter().map(Step::point));
        let cands = filter_robots(&sc.robots, sc.task.min_battery);
        let problem = Problem::new(&sc.robots, &cands, &sc.task, FeasibilityWeights::default());
        let steps: Vec<[f64; 3]> = team_staircase_seeds(&problem, None)
            .iter()
            .map(|s| {
                let mut teams = vec![Vec::new(); model.teams.len()];
                for (&i, &t) in s.members.iter().zip(&s.teams) {
                    teams[t as usize].push(problem.source_index(i as usize));
                }
                model
                    .check(&teams)
                    .unwrap_or_else(|e| panic!("{case}: a step fails: {e}"));
                vector(&model, &teams)
            })
            .collect();
        assert!(
            least.len() >= 10,
            "{case}: a staircase too short to say much"
        );
        assert_eq!(steps.len(), least.len(), "{case}: {steps:?} vs {least:?}");
        for (s, [time, cost]) in steps.iter().zip(least) {
            let known = NOT_LEAST.iter().find(|k| k.0 == seed && k.1 == time);
            let expected = match known {
                Some(&(.., dearer, least)) => {
                    not_least += 1;
                    assert!(
                        (cost - least).abs() <= 1e-6,
                        "{case}: the least at {time} is {cost}"
                    );
                    dearer
                }
                None => cost,
            };
            assert!(
                same(&[s[0], s[1], 0.0], &[time, expected, 0.0]),
                "{case}: step {s:?}, expected ({time}, {expected})"
            );
        }
    }
    assert_eq!(
        not_least,
        NOT_LEAST.len(),
        "an entry of NOT_LEAST met no step"
    );
}

/// The (time, cost) pairs no other pair dominates, latest first (the
/// staircase's order).
fn time_cost_pareto(points: impl Iterator<Item = [f64; 3]>) -> Vec<[f64; 2]> {
    let mut pairs: Vec<[f64; 2]> = points.map(|p| [p[0], p[1]]).collect();
    pairs.sort_by(|a, b| a[0].total_cmp(&b[0]).then(a[1].total_cmp(&b[1])));
    let mut out: Vec<[f64; 2]> = Vec::new();
    for p in pairs {
        // Sorted by time, so kept only when cheaper than every kept pair.
        if out.last().is_none_or(|l| p[1] < l[1] - 1e-6) {
            out.push(p);
        }
    }
    out.reverse();
    out
}

/// The oracle itself: on fleets small enough to enumerate (the first 17
/// robots passing the battery rule in coverage `task`, 9 in coverage
/// `subtasks`), its front is the front of every assignment of the
/// candidates to the teams or to none.
#[test]
fn the_oracle_front_is_the_brute_force_front_on_small_fleets() {
    let mut points = 0;
    for (coverage, candidates) in [(Coverage::Task, 17), (Coverage::Subtasks, 9)] {
        for seed in 1..=8 {
            let mut sc = generate(40, seed, 2);
            sc.task.coverage = coverage;
            sc.robots.retain(|r| r.battery >= sc.task.min_battery);
            sc.robots.truncate(candidates);
            let model = Model::new(&sc.robots, &sc.task);
            assert_eq!(model.candidates().len(), candidates);
            let case = format!("{coverage:?}, seed {seed}");
            let brute = brute_force_front(&model);
            let oracle = front(&model);
            eprintln!("{case}: {} points", brute.len());
            assert_eq!(oracle.points.len(), brute.len(), "{case}");
            for p in &oracle.points {
                assert!(
                    brute.iter().any(|b| same(b, &p.point())),
                    "{case}: {:?}",
                    p.point()
                );
            }
            points += brute.len();
        }
    }
    assert!(points >= 40, "{points} points in all: too few to say much");
}

/// Every assignment of the candidates to the teams or to none, model
/// checked; the vectors no other dominates, one each.
fn brute_force_front(model: &Model) -> Vec<[f64; 3]> {
    let cands = model.candidates();
    let base = model.teams.len() + 1;
    let mut feasible: Vec<[f64; 3]> = Vec::new();
    for code in 0..base.pow(cands.len() as u32) {
        let mut teams = vec![Vec::new(); model.teams.len()];
        let mut rest = code;
        for &i in &cands {
            if rest % base > 0 {
                teams[rest % base - 1].push(i);
            }
            rest /= base;
        }
        if model.check(&teams).is_ok() {
            feasible.push(vector(model, &teams));
        }
    }
    let mut out: Vec<[f64; 3]> = Vec::new();
    for v in &feasible {
        let beaten = feasible.iter().any(|o| dominates(o, v));
        if !beaten && !out.iter().any(|o| same(o, v)) {
            out.push(*v);
        }
    }
    out
}
