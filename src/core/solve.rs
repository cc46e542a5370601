//! The facade every front end uses (the CLI, the node, the evaluation): filter,
//! search, select, split. Algorithm 1 of the paper.
use super::evaluator::Timings;
use super::exact::{exact_front, ExactLimits};
use super::genetic::Genetic;
use super::model::{Coverage, Robot, Task};
use super::optimizer::{self, scaled_init, Init, NoObserver, Observer, Optimizer, Stop};
use super::pareto::Point;
use super::problem::{filter_robots, Archive, FeasibilityWeights, Problem, Thresholds, CAP_TOL};
use super::promethee;
pub use super::qmopso::PsoParams;
use super::qmopso::{Qmopso, ScaledOptions, Variant};
use serde::{Deserialize, Serialize};
use std::fmt;
use std::str::FromStr;
use std::time::{Duration, Instant};

mod focus;
pub use focus::{Criterion, Focus, FrontMode, UnknownFrontMode};

/// The search algorithm.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Algorithm {
    /// Quantum multi-objective PSO (the paper's).
    Qmopso,
    /// NSGA-II baseline.
    Nsga2,
    /// SPEA-II baseline.
    Spea2,
    /// The exact front within the thresholds ([`super::exact`]), within
    /// [`SolverConfig::exact`].
    Exact,
}

/// The QMOPSO profile (and the initialization the baselines share with it).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Profile {
    /// Table I and nothing else.
    Paper,
    /// Made to scale to 10,000+ candidates (the default).
    Scaled,
}

/// An unknown algorithm or profile name.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("unknown {kind} {name:?} (expected one of: {expected})")]
pub struct UnknownName {
    kind: &'static str,
    name: String,
    expected: &'static str,
}

impl FromStr for Algorithm {
    type Err = UnknownName;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "qmopso" => Ok(Algorithm::Qmopso),
            "nsga2" => Ok(Algorithm::Nsga2),
            "spea2" => Ok(Algorithm::Spea2),
            "exact" => Ok(Algorithm::Exact),
            _ => Err(UnknownName {
                kind: "algorithm",
                name: s.to_string(),
                expected: "qmopso, nsga2, spea2, exact",
            }),
        }
    }
}

impl fmt::Display for Algorithm {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Algorithm::Qmopso => "qmopso",
            Algorithm::Nsga2 => "nsga2",
            Algorithm::Spea2 => "spea2",
            Algorithm::Exact => "exact",
        })
    }
}

impl FromStr for Profile {
    type Err = UnknownName;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "paper" => Ok(Profile::Paper),
            "scaled" => Ok(Profile::Scaled),
            _ => Err(UnknownName {
                kind: "profile",
                name: s.to_string(),
                expected: "paper, scaled",
            }),
        }
    }
}

impl fmt::Display for Profile {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Profile::Paper => "paper",
            Profile::Scaled => "scaled",
        })
    }
}

/// Everything that configures one solve.
#[derive(Debug, Clone, PartialEq)]
pub struct SolverConfig {
    /// Search algorithm.
    pub algorithm: Algorithm,
    /// Profile: QMOPSO's variant, and the initialization every algorithm uses
    /// (`paper`: uniform, eqs. 17-20; `scaled`: sparse).
    pub profile: Profile,
    /// Population (swarm) size.
    pub population: usize,
    /// Iterations (generations) after the initial population.
    pub iterations: usize,
    /// PSO constants (eqs. 21-23).
    pub pso: PsoParams,
    /// Options of the scaled QMOPSO.
    pub scaled: ScaledOptions,
    /// Weights of the feasibility degree.
    pub feasibility: FeasibilityWeights,
    /// Seed of the run.
    pub seed: u64,
    /// Apply the battery filter (Algorithm 1 line 3); off only for measurements.
    pub filter: bool,
    /// The solve's wall-time budget: the exact extremes stop at it with the
    /// best found so far, and the search when it is spent (checked between
    /// iterations; the initial population is always evaluated).
    pub deadline: Option<Duration>,
    /// Threads the search may use (QMOPSO's particle updates and evaluations);
    /// the front does not depend on it. Default: the machine's cores.
    pub threads: usize,
    /// Limits of [`Algorithm::Exact`] (default: none); when one is reached the
    /// front found so far is the answer, with [`Outcome::optimal`] false.
    pub exact: ExactLimits,
    /// The whole front (default) or the work the selected coalition needs
    /// (the node's; see [`focus`]). Scaled profile only.
    pub front: FrontMode,
}

/// The machine's cores (1 when unknown): the default of [`SolverConfig::threads`].
pub fn default_threads() -> usize {
    std::thread::available_parallelism().map_or(1, |n| n.get())
}

impl Default for SolverConfig {
    fn default() -> Self {
        SolverConfig {
            algorithm: Algorithm::Qmopso,
            profile: Profile::Scaled,
            population: 100,
            iterations: 100,
            pso: PsoParams::default(),
            scaled: ScaledOptions::default(),
            feasibility: FeasibilityWeights::default(),
            seed: 1,
            filter: true,
            deadline: None,
            threads: default_threads(),
            exact: ExactLimits::none(),
            front: FrontMode::Full,
        }
    }
}

/// A coalition as the front file shows it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CoalitionSummary {
    /// Member ids, sorted.
    pub robots: Vec<String>,
    /// Arrival time of the last member, seconds.
    pub time: f64,
    /// Total deployment cost.
    pub cost: f64,
    /// Number of members.
    pub robot_count: usize,
    /// Coverage `subtasks`: the members of every sub-task's team (the assignment
    /// that makes the coalition feasible). Empty in coverage `task`.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub subtasks: Vec<SubTaskSplit>,
}

impl CoalitionSummary {
    /// The objective vector.
    pub fn point(&self) -> Point {
        [self.time, self.cost, self.robot_count as f64]
    }
}

/// The members serving one sub-task.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SubTaskSplit {
    /// Sub-task name.
    pub name: String,
    /// Member ids serving it, sorted.
    pub robots: Vec<String>,
    /// Whether they cover its requirement.
    pub covered: bool,
}

/// The outcome of a solve: the spec's front file, plus the sub-task split.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Outcome {
    /// `qmopso`, `nsga2`, `spea2` (or `enumerate`).
    pub algorithm: String,
    /// Profile used.
    pub profile: String,
    /// Seed.
    pub seed: u64,
    /// Population size.
    pub population: usize,
    /// Iterations done.
    pub iterations: usize,
    /// Candidates after filtering.
    pub candidates: usize,
    /// Coalitions evaluated.
    pub evaluations: u64,
    /// Optimizer wall time (filtering, search, ranking).
    pub seconds: f64,
    /// Measured parts.
    pub timings: Timings,
    /// The feasible non-dominated coalitions found.
    pub front: Vec<CoalitionSummary>,
    /// The selected coalition, if any passes the thresholds.
    pub selected: Option<CoalitionSummary>,
    /// How the selection went (which rule removed what when nothing is selected).
    pub selection_note: String,
    /// The selected coalition split among the sub-tasks (empty when none).
    #[serde(default)]
    pub subtasks: Vec<SubTaskSplit>,
    /// The coverage mode the front was computed in (`task` or `subtasks`).
    #[serde(default)]
    pub coverage: Coverage,
    /// For `exact`: whether the front is proven to be the exact front within the
    /// thresholds (false when a time or work limit cut the sweep short); absent
    /// for the other algorithms.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub optimal: Option<bool>,
}

/// Solves `task` over `robots` (idle, known robots; the battery filter is applied
/// here when `cfg.filter`).
pub fn solve(robots: &[Robot], task: &Task, cfg: &SolverConfig) -> Outcome {
    solve_observed(robots, task, cfg, &mut NoObserver)
}

/// [`solve`] with an observer called after every iteration.
pub fn solve_observed(
    robots: &[Robot],
    task: &Task,
    cfg: &SolverConfig,
    observer: &mut dyn Observer,
) -> Outcome {
    let start = Instant::now();
    let t = Instant::now();
    let candidates = if cfg.filter {
        filter_robots(robots, task.min_battery)
    } else {
        (0..robots.len()).collect()
    };
    let filter_secs = t.elapsed().as_secs_f64();
    let mut problem = Problem::new(robots, &candidates, task, cfg.feasibility);
    problem.set_search_budget(super::teams::SEARCH_BUDGET_INNER);
    let init = match cfg.profile {
        Profile::Paper => Init::Uniform,
        Profile::Scaled => scaled_init(&problem),
    };
    let Some(mut opt) = optimizer_for(cfg, task, init) else {
        let mut outcome = solve_exact(&problem, task, cfg, robots.len());
        outcome.timings.filter = filter_secs;
        outcome.seconds = start.elapsed().as_secs_f64();
        return outcome;
    };
    let run = search(&problem, task, cfg, opt.as_mut(), observer, start);
    let mut timings = run.timings;
    timings.filter = filter_secs;
    let t = Instant::now();
    let mut outcome = finish(&problem, &run.archive, task, robots.len());
    timings.ranking += t.elapsed().as_secs_f64();
    outcome.algorithm = cfg.algorithm.to_string();
    outcome.profile = cfg.profile.to_string();
    outcome.seed = cfg.seed;
    outcome.population = cfg.population;
    outcome.iterations = run.iterations;
    outcome.evaluations = run.evaluations;
    outcome.timings = timings;
    outcome.seconds = start.elapsed().as_secs_f64();
    outcome
}

/// The optimizer of `cfg.algorithm` (`None` for the exact method).
fn optimizer_for(cfg: &SolverConfig, task: &Task, init: Init) -> Option<Box<dyn Optimizer>> {
    Some(match cfg.algorithm {
        Algorithm::Qmopso => {
            let variant = match cfg.profile {
                Profile::Paper => Variant::Paper,
                Profile::Scaled => Variant::Scaled(cfg.scaled),
            };
            Box::new(Qmopso::new(
                cfg.pso,
                variant,
                cfg.population,
                init,
                task.criteria_weights.as_array(),
            ))
        }
        Algorithm::Nsga2 => Box::new(Genetic::nsga2(cfg.population, init)),
        Algorithm::Spea2 => Box::new(Genetic::spea2(cfg.population, init)),
        Algorithm::Exact => return None,
    })
}

/// The search begun at `start`: the scaled profile starts from the fastest
/// coalition and the greedy covers; the exact extremes and, where they are small
/// enough, the staircases of the front's interior (count by count in coverage
/// `task`, the time-cost one team by team in coverage `subtasks`) join after the
/// first iterations, found beside them, and local moves end it. The paper
/// profile stays as the paper has it. A wall-time budget covers it all.
fn search(
    problem: &Problem,
    task: &Task,
    cfg: &SolverConfig,
    opt: &mut dyn Optimizer,
    observer: &mut dyn Observer,
    start: Instant,
) -> optimizer::RunResult {
    let deadline = cfg.deadline.map(|d| start + d);
    let focus = Focus::of(cfg.front, &task.criteria_weights);
    let (mut seeds, mut quick_secs, mut late) = (Vec::new(), 0.0, None);
    if cfg.profile == Profile::Scaled {
        let t = Instant::now();
        seeds = super::extreme_seeds::quick(problem);
        quick_secs = t.elapsed().as_secs_f64();
        late = late_seeds(problem, task, focus, &seeds, cfg, deadline);
    }
    let stop = Stop {
        iterations: cfg.iterations,
        max_evaluations: None,
        deadline: cfg.deadline.map(|d| d.saturating_sub(start.elapsed())),
    };
    let first = &seeds;
    let seeds = optimizer::Seeds { first, late };
    let mut run = optimizer::run_seeded(problem, opt, stop, cfg.seed, observer, cfg.threads, seeds);
    if cfg.profile == Profile::Scaled {
        // Local moves on the front's coalitions (each result weakly
        // dominates its start; see `polish`): on every one, or on the pick
        // alone for one criterion's least.
        let t = Instant::now();
        let best = match focus {
            Focus::Full | Focus::Mixed(_) => None,
            Focus::One(_) => Some((task.criteria_weights.as_array(), 1)),
        };
        super::polish::polish(problem, &mut run.archive, deadline, best);
        run.timings.interior += t.elapsed().as_secs_f64();
    }
    run.timings.extremes += quick_secs;
    run
}

/// Iterations of a scaled search before the exact extremes and the
/// staircases join the repository (see [`optimizer::Late`]), as a share of
/// the configured iterations.
pub const LATE_SEEDS_SHARE: f64 = 0.75;

/// The scaled profile's late seeds: the exact extremes' searches and then the
/// staircases from every extreme (none when no coalition is feasible); under
/// the `focus` of a single criterion only its exact extreme (for time, with
/// the cheapest coalition of that time).
fn late_seeds<'a>(
    problem: &'a Problem,
    task: &Task,
    focus: Focus,
    quick: &[super::extreme_seeds::Seeded],
    cfg: &SolverConfig,
    deadline: Option<Instant>,
) -> Option<optimizer::Late<'a>> {
    if quick.is_empty() {
        return None;
    }
    let w = &task.criteria_weights;
    let weighted = match focus {
        Focus::One(c) => super::extreme_seeds::Weighted {
            time: c == Criterion::Time,
            cost: c == Criterion::Cost,
            count: c == Criterion::Count,
            only: true,
        },
        Focus::Full | Focus::Mixed(_) => super::extreme_seeds::Weighted {
            time: true,
            cost: w.cost > 0.0,
            count: w.robots > 0.0,
            only: false,
        },
    };
    let left = move || deadline.map(|d| d.saturating_duration_since(Instant::now()));
    let jobs = super::extreme_seeds::exact_jobs(problem, quick, weighted, deadline);
    let quick = quick.to_vec();
    let then = move |found: &[super::extreme_seeds::Seeded]| {
        let mut all = quick;
        all.extend_from_slice(found);
        if focus == Focus::One(Criterion::Time) {
            return focus::cheapest_of_the_fastest(problem, &all, left())
                .into_iter()
                .collect();
        }
        if !focus.stairs() {
            return Vec::new();
        }
        let mut stairs = super::interior::staircase_seeds(problem, &all, left());
        stairs.extend(super::interior::team_staircase_seeds(problem, left()));
        stairs
    };
    Some(optimizer::Late {
        after: (cfg.iterations as f64 * LATE_SEEDS_SHARE).round() as usize,
        jobs,
        then: Some(Box::new(then)),
    })
}

/// Builds the outcome's front, selection and split from a final repository.
/// `fleet` is the number of robots before filtering (for the notes). The run's
/// bookkeeping fields (algorithm, seed, counts, timings) are left for the caller.
pub fn finish(problem: &Problem, archive: &Archive, task: &Task, fleet: usize) -> Outcome {
    let mut front: Vec<CoalitionSummary> = archive
        .entries()
        .iter()
        .map(|e| summary(problem, &e.members, e.eval.point, &e.teams))
        .collect();
    front.sort_by(|a, b| {
        a.time
            .total_cmp(&b.time)
            .then(a.cost.total_cmp(&b.cost))
            .then(a.robot_count.cmp(&b.robot_count))
    });
    let selection = select(
        &front,
        &problem.thresholds,
        task.criteria_weights.as_array(),
    );
    let selection_note = match (&selection, front.is_empty()) {
        (Ok(_), _) => format!(
            "selected by PROMETHEE II (weights time {}, cost {}, robots {}) among {} coalitions within the thresholds",
            task.criteria_weights.time,
            task.criteria_weights.cost,
            task.criteria_weights.robots,
            front.len() - threshold_drops(&front, &problem.thresholds).iter().sum::<usize>()
        ),
        (Err(note), false) => note.to_string(),
        (Err(_), true) => empty_front_note(problem, archive, fleet),
    };
    let selected = selection.ok().map(|i| front[i].clone());
    let subtasks = match &selected {
        Some(s) if problem.coverage() == Coverage::Subtasks => teams_of(problem, task, s),
        Some(s) => split_subtasks(problem, task, &s.robots),
        None => Vec::new(),
    };
    Outcome {
        algorithm: String::new(),
        profile: String::new(),
        seed: 0,
        population: 0,
        iterations: 0,
        candidates: problem.len(),
        evaluations: 0,
        seconds: 0.0,
        timings: Timings::default(),
        front,
        selected,
        selection_note,
        subtasks,
        coverage: problem.coverage(),
        optimal: None,
    }
}

/// [`Algorithm::Exact`]: the exact front, selected and split like any other.
/// `evaluations` counts the programs solved (each integer program's solution is
/// one evaluated coalition); a problem the exact method refuses gives an empty
/// front whose note says why.
fn solve_exact(problem: &Problem, task: &Task, cfg: &SolverConfig, fleet: usize) -> Outcome {
    let (archive, optimal, programs, error) = match exact_front(problem, &cfg.exact) {
        Ok(f) => (f.archive, f.optimal, f.subproblems + f.relaxations, None),
        Err(e) => (Archive::new(), false, 0, Some(e)),
    };
    let t = Instant::now();
    let mut outcome = finish(problem, &archive, task, fleet);
    outcome.timings.ranking = t.elapsed().as_secs_f64();
    if let Some(e) = error {
        outcome.selection_note = format!("the exact algorithm cannot solve this task: {e}");
    } else if !optimal {
        outcome.selection_note = format!(
            "{} (the exact sweep reached its limit: the front is the best found so far, not proven optimal)",
            outcome.selection_note
        );
    }
    outcome.algorithm = cfg.algorithm.to_string();
    outcome.profile = cfg.profile.to_string();
    outcome.seed = cfg.seed;
    outcome.evaluations = programs;
    outcome.optimal = Some(optimal);
    outcome
}

/// The teams of a feasible coalition in coverage `subtasks` (every one covered).
fn teams_of(problem: &Problem, task: &Task, c: &CoalitionSummary) -> Vec<SubTaskSplit> {
    if !c.subtasks.is_empty() {
        return c.subtasks.clone();
    }
    // A single sub-task: every member serves it.
    task.subtasks
        .iter()
        .map(|st| SubTaskSplit {
            name: st.name.clone(),
            robots: c.robots.clone(),
            covered: problem.teams() == 1,
        })
        .collect()
}

/// A front entry as the front file shows it; in coverage `subtasks` with several
/// sub-tasks, with the teams of an exact feasible assignment.
pub fn summary(
    problem: &Problem,
    members: &[u32],
    point: Point,
    known: &[u16],
) -> CoalitionSummary {
    let mut robots: Vec<String> = members
        .iter()
        .map(|&m| problem.id(m as usize).to_string())
        .collect();
    robots.sort();
    let subtasks = match problem.team_rules() {
        Some(rules) => {
            let teams = problem.teams_of(members, known, &mut Default::default());
            (0..rules.len())
                .map(|t| {
                    let mut ids: Vec<String> = members
                        .iter()
                        .zip(teams.iter().flatten())
                        .filter(|(_, &k)| k as usize == t)
                        .map(|(&m, _)| problem.id(m as usize).to_string())
                        .collect();
                    ids.sort();
                    SubTaskSplit {
                        name: rules.name(t).to_string(),
                        robots: ids,
                        covered: teams.is_some(),
                    }
                })
                .collect()
        }
        None => Vec::new(),
    };
    CoalitionSummary {
        robots,
        time: point[0],
        cost: point[1],
        robot_count: members.len(),
        subtasks,
    }
}

/// How many front members each threshold removes (`[max_time, max_cost, max_robots]`,
/// each coalition counted under the first threshold it breaks).
fn threshold_drops(front: &[CoalitionSummary], th: &Thresholds) -> [usize; 3] {
    let mut drops = [0; 3];
    for c in front {
        match th.violated(&c.point()) {
            Some("max_time") => drops[0] += 1,
            Some("max_cost") => drops[1] += 1,
            Some(_) => drops[2] += 1,
            None => {}
        }
    }
    drops
}

/// Why [`select`] chose no coalition; its message is the outcome's note.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum NoSelection {
    /// The front is empty.
    #[error("no feasible coalition was found")]
    EmptyFront,
    /// Every coalition of the front breaks a threshold.
    #[error("all {front} feasible coalitions on the front break a threshold: {breaks}")]
    OverThresholds {
        /// Coalitions on the front.
        front: usize,
        /// How many break which threshold, e.g. `2 over max_robots (2)`.
        breaks: String,
    },
    /// PROMETHEE II had nothing to rank.
    #[error("no coalition to rank")]
    NothingToRank,
    /// PROMETHEE II failed.
    #[error("ranking failed: {0}")]
    Ranking(#[from] promethee::PrometheeError),
}

/// Selection (Algorithm 1 lines 10-20): drop the front members over a threshold,
/// rank the rest with PROMETHEE II (V-shape preference with the range as `p`,
/// weights normalized) and take the highest net flow, ties broken by the spec's
/// rules. Returns the index into `front`, or which rule removed what.
pub fn select(
    front: &[CoalitionSummary],
    th: &Thresholds,
    weights: [f64; 3],
) -> Result<usize, NoSelection> {
    let kept: Vec<usize> = (0..front.len())
        .filter(|&i| th.violated(&front[i].point()).is_none())
        .collect();
    if kept.is_empty() {
        if front.is_empty() {
            return Err(NoSelection::EmptyFront);
        }
        let d = threshold_drops(front, th);
        let mut parts = Vec::new();
        for (k, (name, limit)) in [
            ("max_time", format_limit(th.max_time)),
            ("max_cost", format_limit(th.max_cost)),
            ("max_robots", format_limit(th.max_robots as f64)),
        ]
        .iter()
        .enumerate()
        {
            if d[k] > 0 {
                parts.push(format!("{} over {name} ({limit})", d[k]));
            }
        }
        return Err(NoSelection::OverThresholds {
            front: front.len(),
            breaks: parts.join(", "),
        });
    }
    let points: Vec<Point> = kept.iter().map(|&i| front[i].point()).collect();
    let ids: Vec<&[String]> = kept.iter().map(|&i| front[i].robots.as_slice()).collect();
    match promethee::select(&points, &ids, weights)? {
        Some(k) => Ok(kept[k]),
        None => Err(NoSelection::NothingToRank),
    }
}

fn format_limit(x: f64) -> String {
    if x >= 1e300 {
        "none".into()
    } else {
        format!("{x}")
    }
}

fn empty_front_note(problem: &Problem, archive: &Archive, fleet: usize) -> String {
    if problem.is_empty() {
        return format!("no candidates: none of the {fleet} robots passed the filter (idle, known, battery >= min_battery)");
    }
    // Is the task coverable at all by every candidate together?
    let all: Vec<u32> = (0..problem.len() as u32).collect();
    let (sat_t, sat_c) = problem.satisfaction(&all, &mut Default::default());
    if let (Some(rules), true) = (problem.team_rules(), sat_t < 1.0 || sat_c < 1.0) {
        let mut sums = vec![0.0; problem.ext_width()];
        problem.add_rows(&all, &mut sums);
        let alone = rules.uncoverable(&sums);
        let names: Vec<&str> = alone.iter().map(|&t| rules.name(t)).collect();
        return if names.is_empty() {
            format!(
                "no feasible coalition exists: no assignment of the {} candidates staffs every sub-task at once (the best found meets {:.0}% of the sub-tasks' capability requirements and {:.0}% of their locational constraints)",
                problem.len(),
                sat_t * 100.0,
                sat_c * 100.0
            )
        } else {
            format!(
                "no feasible coalition exists: sub-task {} cannot be staffed (all {} candidates together do not cover its requirement and constraints)",
                names.join(", "),
                problem.len()
            )
        };
    }
    if sat_t < 1.0 || sat_c < 1.0 {
        return format!(
            "no feasible coalition exists: all {} candidates together meet {:.0}% of the capability requirements and {:.0}% of the locational constraints",
            problem.len(),
            sat_t * 100.0,
            sat_c * 100.0
        );
    }
    match archive.best_infeasible() {
        Some(b) => format!(
            "no feasible coalition was found among {} candidates (best found: sat_T {:.2}, sat_C {:.2} with {} robots)",
            problem.len(),
            b.eval.sat_t,
            b.eval.sat_c,
            b.members.len()
        ),
        None => format!("no feasible coalition was found among {} candidates", problem.len()),
    }
}

/// Splits the selected members among the sub-tasks (each member serves exactly
/// one, paper eq. 16): greedily, the (member, sub-task) pair that covers most of a
/// sub-task's remaining requirement (relative to it) first; members that help no
/// sub-task go to the sub-task with the largest requirement; then a local search of
/// single moves and pairwise swaps that lowers first the number of uncovered
/// sub-tasks, then their total relative shortfall. Coverage counts capability sums
/// per sub-task (locational constraints are decided on the whole coalition). A
/// trimmed coalition has little slack, so covering every sub-task is not always
/// possible even when the coalition covers the task; `covered` says so truthfully.
pub fn split_subtasks(problem: &Problem, task: &Task, robots: &[String]) -> Vec<SubTaskSplit> {
    let index: std::collections::HashMap<&str, usize> =
        (0..problem.len()).map(|i| (problem.id(i), i)).collect();
    let members: Vec<usize> = robots
        .iter()
        .filter_map(|r| index.get(r.as_str()).copied())
        .collect();
    let reqs: Vec<Vec<f64>> = task
        .subtasks
        .iter()
        .map(|s| s.sensing.iter().chain(&s.actuating).copied().collect())
        .collect();
    let mut split = Split {
        problem,
        dims: problem.dims(),
        deficit: reqs.clone(),
        owner: vec![None; members.len()],
        members,
        reqs,
    };
    split.greedy();
    split.rest_to_largest();
    split.local_search();
    (0..split.reqs.len())
        .map(|s| {
            let mut robots: Vec<String> = (split.members.iter().enumerate())
                .filter(|(mi, _)| split.owner[*mi] == Some(s))
                .map(|(_, &m)| problem.id(m).to_string())
                .collect();
            robots.sort();
            SubTaskSplit {
                name: task.subtasks[s].name.clone(),
                robots,
                covered: covered(&split.deficit[s]),
            }
        })
        .collect()
}

/// A sub-task split in the making ([`split_subtasks`]).
struct Split<'a> {
    problem: &'a Problem,
    dims: usize,
    /// The members (candidate indices).
    members: Vec<usize>,
    /// Every sub-task's requirement (sensing then actuating).
    reqs: Vec<Vec<f64>>,
    /// What every sub-task still lacks.
    deficit: Vec<Vec<f64>>,
    /// Every member's sub-task.
    owner: Vec<Option<usize>>,
}

/// All of a sub-task's deficit is covered.
fn covered(def: &[f64]) -> bool {
    def.iter().all(|&d| d <= CAP_TOL)
}

impl Split<'_> {
    /// What capabilities `caps` bring to sub-task `s`, relative to its requirement.
    fn gain(&self, s: usize, caps: &[f64]) -> f64 {
        let (def, req) = (&self.deficit[s], &self.reqs[s]);
        (0..self.dims)
            .filter(|&c| def[c] > CAP_TOL)
            .map(|c| caps[c].min(def[c]) / req[c])
            .sum()
    }

    /// Greedy: the (member, sub-task) pair with the largest gain, while one gains.
    fn greedy(&mut self) {
        loop {
            let mut best: Option<(usize, usize, f64)> = None;
            for (mi, &m) in self.members.iter().enumerate() {
                if self.owner[mi].is_some() {
                    continue;
                }
                for s in 0..self.reqs.len() {
                    let g = self.gain(s, self.problem.caps(m));
                    if g > 1e-12 && best.is_none_or(|b| g > b.2) {
                        best = Some((mi, s, g));
                    }
                }
            }
            let Some((mi, s, _)) = best else { break };
            self.owner[mi] = Some(s);
            for (d, c) in self.deficit[s]
                .iter_mut()
                .zip(self.problem.caps(self.members[mi]))
            {
                *d -= c;
            }
        }
    }

    /// The members that gained nothing go to the sub-task of largest requirement.
    fn rest_to_largest(&mut self) {
        let reqs = &self.reqs;
        let largest = (0..reqs.len())
            .max_by(|&a, &b| {
                reqs[a]
                    .iter()
                    .sum::<f64>()
                    .total_cmp(&reqs[b].iter().sum::<f64>())
            })
            .unwrap_or(0);
        for o in self.owner.iter_mut() {
            if o.is_none() {
                *o = Some(largest);
            }
        }
    }

    /// `(uncovered sub-tasks, total relative shortfall)`.
    fn score(&self) -> (usize, f64) {
        let uncovered = self.deficit.iter().filter(|d| !covered(d)).count();
        let short: f64 = (self.deficit.iter().zip(&self.reqs))
            .map(|(d, r)| {
                d.iter()
                    .zip(r)
                    .filter(|(&x, _)| x > CAP_TOL)
                    .map(|(&x, &q)| x / q)
                    .sum::<f64>()
            })
            .sum();
        (uncovered, short)
    }

    /// Moves capabilities `caps` from sub-task `from` to `to`.
    fn shift(&mut self, caps: &[f64], from: usize, to: usize) {
        for (c, &x) in caps.iter().enumerate() {
            self.deficit[from][c] += x;
            self.deficit[to][c] -= x;
        }
    }

    /// Local search on [`Split::score`], lexicographic: single moves and
    /// pairwise swaps, first improvement, until none improves.
    fn local_search(&mut self) {
        let mut current = self.score();
        for _pass in 0..4 * self.members.len().max(1) {
            if current.0 == 0 {
                break;
            }
            match self.improve(current) {
                Some(sc) => current = sc,
                None => break,
            }
        }
    }

    /// The first move or swap that improves on `current`, made; its score.
    fn improve(&mut self, current: (usize, f64)) -> Option<(usize, f64)> {
        let better =
            |a: (usize, f64), b: (usize, f64)| a.0 < b.0 || (a.0 == b.0 && a.1 < b.1 - 1e-12);
        let problem = self.problem;
        for mi in 0..self.members.len() {
            let Some(from) = self.owner[mi] else { continue };
            let caps_i = problem.caps(self.members[mi]);
            for to in (0..self.reqs.len()).filter(|&t| t != from) {
                self.shift(caps_i, from, to);
                let sc = self.score();
                if better(sc, current) {
                    self.owner[mi] = Some(to);
                    return Some(sc);
                }
                self.shift(caps_i, to, from);
            }
            for mj in (mi + 1)..self.members.len() {
                let Some(other) = self.owner[mj] else {
                    continue;
                };
                if other == from {
                    continue;
                }
                let caps_j = problem.caps(self.members[mj]);
                self.shift(caps_i, from, other);
                self.shift(caps_j, other, from);
                let sc = self.score();
                if better(sc, current) {
                    self.owner[mi] = Some(other);
                    self.owner[mj] = Some(from);
                    return Some(sc);
                }
                self.shift(caps_j, from, other);
                self.shift(caps_i, other, from);
            }
        }
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::core::model::CriteriaWeights;

    fn robot(id: &str, s: [f64; 2]) -> Robot {
        Robot::for_tests(id, &s, &[0.0])
    }

    fn task(subs: &[[f64; 2]]) -> Task {
        let names: Vec<String> = (0..subs.len()).map(|k| format!("s{k}")).collect();
        let subs: Vec<(&str, &[f64], &[f64])> = (names.iter().zip(subs))
            .map(|(n, s)| (n.as_str(), &s[..], &[0.0][..]))
            .collect();
        Task::for_tests(&subs)
    }

    #[test]
    fn split_covers_every_subtask_when_possible() {
        // Greedy on relative cover would give a the first sub-task's 2 and strand
        // the second; the local search fixes it: a -> s1 ([0, 2]), b + c -> s0.
        let robots = vec![
            robot("a", [2.0, 2.0]),
            robot("b", [1.0, 0.0]),
            robot("c", [1.0, 0.0]),
        ];
        let t = task(&[[2.0, 0.0], [0.0, 2.0]]);
        let idx: Vec<usize> = (0..3).collect();
        let p = Problem::new(&robots, &idx, &t, FeasibilityWeights::default());
        let ids: Vec<String> = ["a", "b", "c"].iter().map(|s| s.to_string()).collect();
        let split = split_subtasks(&p, &t, &ids);
        assert!(split.iter().all(|s| s.covered), "{split:?}");
        let mut all: Vec<String> = split.iter().flat_map(|s| s.robots.clone()).collect();
        all.sort();
        assert_eq!(all, ids, "each member serves exactly one sub-task");
    }

    #[test]
    fn split_reports_uncoverable_subtasks_truthfully() {
        let robots = vec![robot("a", [1.0, 1.0])];
        let t = task(&[[1.0, 0.0], [0.0, 1.0]]);
        let p = Problem::new(&robots, &[0], &t, FeasibilityWeights::default());
        let split = split_subtasks(&p, &t, &["a".to_string()]);
        assert_eq!(split.iter().filter(|s| s.covered).count(), 1);
    }

    #[test]
    fn selection_drops_threshold_breakers_and_says_why() {
        let c = |t: f64, n: usize| CoalitionSummary {
            robots: (0..n).map(|i| format!("r{i}")).collect(),
            time: t,
            cost: 1.0,
            robot_count: n,
            subtasks: Vec::new(),
        };
        let front = vec![c(10.0, 60), c(20.0, 3)];
        let th = Thresholds {
            max_robots: 50,
            max_time: 1e9,
            max_cost: 1e9,
        };
        assert_eq!(select(&front, &th, [1.0, 0.0, 0.0]), Ok(1));
        let th = Thresholds {
            max_robots: 2,
            max_time: 1e9,
            max_cost: 1e9,
        };
        let note = select(&front, &th, [1.0, 0.0, 0.0])
            .unwrap_err()
            .to_string();
        assert!(note.contains("2 over max_robots (2)"), "{note}");
    }

    #[test]
    fn names_round_trip() {
        for a in [
            Algorithm::Qmopso,
            Algorithm::Nsga2,
            Algorithm::Spea2,
            Algorithm::Exact,
        ] {
            assert_eq!(a.to_string().parse::<Algorithm>(), Ok(a));
        }
        for p in [Profile::Paper, Profile::Scaled] {
            assert_eq!(p.to_string().parse::<Profile>(), Ok(p));
        }
        assert!("pso".parse::<Algorithm>().is_err());
    }

    /// A spent wall-time budget stops the exact extremes and the search at
    /// once: no iteration runs, and the answer still selects a feasible
    /// coalition from the seeds (the fastest and the greedy covers).
    #[test]
    fn a_spent_budget_answers_from_the_seeds() {
        let mut sc = crate::core::generate::generate(1000, 2, 4);
        sc.task.criteria_weights = CriteriaWeights {
            time: 0.0,
            cost: 1.0,
            robots: 0.0,
        };
        let budgeted = SolverConfig {
            deadline: Some(Duration::ZERO),
            ..SolverConfig::default()
        };
        let out = solve(&sc.robots, &sc.task, &budgeted);
        assert_eq!(out.iterations, 0);
        assert!(out.selected.is_some(), "{}", out.selection_note);
        let full = solve(&sc.robots, &sc.task, &SolverConfig::default());
        assert_eq!(full.iterations, 100);
        let cost = |o: &Outcome| o.selected.as_ref().map_or(f64::NAN, |c| c.cost);
        assert!(cost(&out) >= cost(&full) - 1e-9);
    }

    /// The exact extremes and staircases found beside the search give the
    /// same answer on one thread and on two, in both coverages (that the
    /// front holds the cheapest and smallest is checked against an independent
    /// oracle in tests/it/extremes.rs).
    #[test]
    fn late_seeds_give_the_same_answer_on_any_threads() {
        use crate::core::model::Coverage;
        for (coverage, seed) in [(Coverage::Task, 1), (Coverage::Subtasks, 2)] {
            let mut sc = crate::core::generate::generate(1000, seed, 4);
            sc.task.coverage = coverage;
            let go = |threads| {
                let cfg = SolverConfig {
                    threads,
                    ..SolverConfig::default()
                };
                let o = solve(&sc.robots, &sc.task, &cfg);
                let front: Vec<_> = o
                    .front
                    .iter()
                    .map(|c| (c.robots.clone(), c.time, c.cost))
                    .collect();
                (front, o.selected.map(|c| c.robots))
            };
            assert_eq!(go(1), go(2), "{coverage:?}");
        }
    }
}
