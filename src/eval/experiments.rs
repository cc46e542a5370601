//! The experiments: they generate the scenarios, run the optimizers and fill a
//! [`RawData`] with runs, metrics, coverage pairs, snapshots and exact fronts.
use super::cpu::timed;
use super::experiment_plan::{configs, Config, Plan, Size};
use super::raw::{
    ConvergenceRecord, CoverageRecord, ExactRecord, FrontRecord, MetricRecord, RawData, RunRecord,
    SeedRecord, SnapshotRecord,
};
use crate::core::enumerate::true_front;
use crate::core::exact::{exact_front, ExactError, ExactFront, ExactLimits};
use crate::core::generate;
use crate::core::metrics::{hypervolume, reference_set, MetricsReport, Point};
use crate::core::model::{Coverage, Scenario};
use crate::core::optimizer::{Observer, Snapshots};
use crate::core::pareto::{same_point, weakly_dominates};
use crate::core::problem::{filter_robots, FeasibilityWeights, Problem};
use crate::core::solve::{solve_observed, Algorithm, Outcome, Profile, SolverConfig};
use std::collections::HashMap;
use std::time::{Duration, Instant};

/// A generated scenario in the paper's coverage mode (`task`): the evaluation
/// reproduces the paper's model.
fn generate(robots: usize, seed: u64, demand: u32) -> Scenario {
    generate_in(Coverage::Task, robots, seed, demand)
}

/// A generated scenario in coverage mode `coverage`.
pub(super) fn generate_in(coverage: Coverage, robots: usize, seed: u64, demand: u32) -> Scenario {
    let mut s = generate::generate(robots, seed, demand);
    s.task.coverage = coverage;
    s
}

/// The fronts of every scenario of the quality benchmark, keyed by `(robots,
/// seed)`: `(run id, configuration, front)` per configuration.
pub type ScenarioFronts = HashMap<(usize, u64), Vec<(String, Config, Vec<Point>)>>;

/// One scenario of an experiment: what its records are filed under.
#[derive(Debug, Clone, Copy)]
pub(super) struct Case<'a> {
    /// The experiment (`small`, `quality`, ...).
    pub(super) experiment: &'a str,
    /// The scenario's size.
    pub(super) size: Size,
    /// The scenario's (and the optimizers') seed.
    pub(super) seed: u64,
}

/// Progress lines on stderr, prefixed with the elapsed time.
#[derive(Debug)]
pub struct Progress {
    start: Instant,
    quiet: bool,
}

impl Progress {
    /// Starts the clock; `quiet` suppresses the output.
    pub fn new(quiet: bool) -> Progress {
        Progress {
            start: Instant::now(),
            quiet,
        }
    }

    /// Seconds since the start.
    pub fn elapsed(&self) -> f64 {
        self.start.elapsed().as_secs_f64()
    }

    /// Prints one progress line.
    pub fn say(&self, message: &str) {
        if !self.quiet {
            eprintln!("[evaluate {:>6.1} s] {message}", self.elapsed());
        }
    }
}

/// The configuration ids of the long NSGA-II reference runs.
pub fn long_config(profile: Profile) -> Config {
    let mut c = Config::new(Algorithm::Nsga2, profile);
    c.id.push_str("-long");
    c.label.push_str(", long run");
    c
}

/// Runs one optimizer on a scenario.
pub(super) fn run(
    scenario: &Scenario,
    cfg: &Config,
    population: usize,
    iterations: usize,
    seed: u64,
    observer: &mut dyn Observer,
) -> Outcome {
    let solver = SolverConfig {
        algorithm: cfg.algorithm,
        profile: cfg.profile,
        population,
        iterations,
        seed,
        filter: cfg.filter,
        // One thread for every algorithm: the times compare the algorithms'
        // work, not whether the machine's other cores were free (QMOPSO's front
        // is the same for any number of threads).
        threads: 1,
        ..SolverConfig::default()
    };
    solve_observed(&scenario.robots, &scenario.task, &solver, observer)
}

pub(super) fn run_id(experiment: &str, robots: usize, seed: u64, config: &str) -> String {
    format!("{experiment}/{robots}/{seed}/{config}")
}

pub(super) fn record(
    id: String,
    experiment: &str,
    size: Size,
    seed: u64,
    cfg: &Config,
    o: &Outcome,
) -> RunRecord {
    RunRecord {
        id,
        experiment: experiment.into(),
        robots: size.robots,
        demand: size.demand,
        seed,
        config: cfg.id.clone(),
        population: o.population,
        iterations: o.iterations,
        candidates: o.candidates,
        evaluations: o.evaluations,
        seconds: o.seconds,
        cpu_seconds: None,
        t_filter: o.timings.filter,
        t_evaluate: o.timings.evaluate,
        t_feasibility: o.timings.feasibility,
        t_repository: o.timings.repository,
        t_ranking: o.timings.ranking,
        t_repair: o.timings.repair,
        front_size: o.front.len(),
        selected_time: o.selected.as_ref().map(|s| s.time),
        selected_cost: o.selected.as_ref().map(|s| s.cost),
        selected_robots: o.selected.as_ref().map(|s| s.robot_count),
        repeat: 0,
    }
}

/// The id of the `repeat`-th run of a timing case (the first keeps the plain id).
fn repeated(id: String, repeat: usize) -> String {
    if repeat == 0 {
        id
    } else {
        format!("{id}/r{repeat}")
    }
}

pub(super) fn points(o: &Outcome) -> Vec<Point> {
    o.front.iter().map(|c| c.point()).collect()
}

pub(super) fn problem_of(scenario: &Scenario) -> Problem {
    let c = filter_robots(&scenario.robots, scenario.task.min_battery);
    Problem::new(
        &scenario.robots,
        &c,
        &scenario.task,
        FeasibilityWeights::default(),
    )
}

/// Same set of objective vectors (each vector of one is in the other).
fn same_front(a: &[Point], b: &[Point]) -> bool {
    a.len() == b.len() && a.iter().all(|p| b.iter().any(|q| same_point(p, q)))
}

/// The runs of one scenario: `(run id, configuration, front)`.
pub(super) struct Fronts {
    pub(super) items: Vec<(String, Config, Vec<Point>)>,
}

impl Fronts {
    /// Metric records of every front against `reference` (`None`: the union), and
    /// the coverage pairs when `coverage` is set.
    pub(super) fn metrics(
        &self,
        raw: &mut RawData,
        case: Case,
        reference: &str,
        truth: Option<&[Point]>,
        coverage: bool,
    ) {
        let Case {
            experiment,
            size,
            seed,
        } = case;
        let named: Vec<(&str, &[Point])> = self
            .items
            .iter()
            .map(|(_, c, p)| (c.id.as_str(), p.as_slice()))
            .collect();
        let report = MetricsReport::compute(&named, truth);
        for ((id, cfg, _), m) in self.items.iter().zip(&report.fronts) {
            raw.metrics.push(MetricRecord {
                run: id.clone(),
                experiment: experiment.into(),
                robots: size.robots,
                seed,
                config: cfg.id.clone(),
                reference: reference.into(),
                reference_size: report.reference_size,
                front_size: m.size,
                error_ratio: m.error_ratio,
                spacing: m.spacing,
                spacing_normalized: m.spacing_normalized,
                hypervolume: m.hypervolume,
            });
        }
        if coverage {
            for (i, (_, a, _)) in self.items.iter().enumerate() {
                for (j, (_, b, _)) in self.items.iter().enumerate() {
                    if i != j {
                        raw.coverage.push(CoverageRecord {
                            experiment: experiment.into(),
                            robots: size.robots,
                            seed,
                            a: a.id.clone(),
                            b: b.id.clone(),
                            value: report.coverage[i][j],
                        });
                    }
                }
            }
        }
    }

    fn union(&self) -> Vec<Point> {
        let refs: Vec<&[Point]> = self.items.iter().map(|(_, _, p)| p.as_slice()).collect();
        reference_set(&refs)
    }
}

/// Runs the six configurations on one scenario, recording runs and fronts.
pub(super) fn run_all(
    raw: &mut RawData,
    progress: &Progress,
    case: Case,
    scenario: &Scenario,
    (population, iterations): (usize, usize),
    mut observe: Option<&mut HashMap<String, Snapshots>>,
) -> Fronts {
    let Case {
        experiment,
        size,
        seed,
    } = case;
    let mut items = Vec::new();
    for cfg in configs() {
        let id = run_id(experiment, size.robots, seed, &cfg.id);
        let mut snaps = Snapshots {
            every: true,
            ..Snapshots::default()
        };
        let outcome = match observe.as_deref_mut() {
            Some(_) => run(scenario, &cfg, population, iterations, seed, &mut snaps),
            None => run(
                scenario,
                &cfg,
                population,
                iterations,
                seed,
                &mut crate::core::optimizer::NoObserver,
            ),
        };
        if let Some(map) = observe.as_deref_mut() {
            map.insert(cfg.id.clone(), snaps);
        }
        progress.say(&format!(
            "{experiment}: {} robots, seed {seed}, {}: {:.2} s, {} front points",
            size.robots,
            cfg.label,
            outcome.seconds,
            outcome.front.len()
        ));
        raw.runs
            .push(record(id.clone(), experiment, size, seed, &cfg, &outcome));
        let p = points(&outcome);
        raw.fronts.push(FrontRecord {
            id: id.clone(),
            points: p.clone(),
        });
        items.push((id, cfg, p));
    }
    Fronts { items }
}

/// Test case 1 at the smallest size: scans seeds for non-empty true fronts, checks
/// the exact method against enumeration on each, and compares the six
/// configurations against the true front.
pub fn small(plan: &Plan, raw: &mut RawData, progress: &Progress) {
    let sp = &plan.small;
    let first = plan.seeds.first().copied().unwrap_or(1);
    let mut used = 0;
    let mut seed = first;
    while used < sp.seeds && seed < first + sp.max_scan {
        let scenario = generate(sp.size.robots, seed, sp.size.demand);
        let problem = problem_of(&scenario);
        let truth = match true_front(&problem) {
            Ok(e) => e.archive.points(),
            Err(e) => {
                progress.say(&format!("small: seed {seed} skipped: {e}"));
                seed += 1;
                continue;
            }
        };
        let exact_matches = exact_front(&problem, &ExactLimits::none())
            .is_ok_and(|f| same_front(&f.points(), &truth));
        let use_it = !truth.is_empty();
        raw.seed_scan.push(SeedRecord {
            robots: sp.size.robots,
            demand: sp.size.demand,
            seed,
            candidates: problem.len(),
            true_front_size: truth.len(),
            exact_matches,
            used: use_it,
        });
        if use_it {
            used += 1;
            raw.fronts.push(FrontRecord {
                id: format!("true/{}/{seed}", sp.size.robots),
                points: truth.clone(),
            });
            let case = Case {
                experiment: "small",
                size: sp.size,
                seed,
            };
            let budget = (sp.population, sp.iterations);
            let fronts = run_all(raw, progress, case, &scenario, budget, None);
            fronts.metrics(raw, case, "true", Some(&truth), true);
        } else {
            progress.say(&format!(
                "small: seed {seed} has no feasible coalition (empty true front), skipped"
            ));
        }
        seed += 1;
    }
}

/// The quality benchmark (and test case 1 at the larger sizes): every size and
/// seed, the six configurations, metrics against the union, coverage pairs; at the
/// largest size also the long NSGA-II runs and the convergence curves. Returns
/// the fronts of every scenario, keyed by `(robots, seed)`, for the exact
/// comparison.
pub fn quality(plan: &Plan, raw: &mut RawData, progress: &Progress) -> ScenarioFronts {
    let mut kept = HashMap::new();
    let largest = plan.largest();
    for &size in &plan.quality_sizes {
        for &seed in &plan.seeds {
            let scenario = generate(size.robots, seed, size.demand);
            let is_largest = Some(size) == largest;
            let mut snaps: HashMap<String, Snapshots> = HashMap::new();
            let case = Case {
                experiment: "quality",
                size,
                seed,
            };
            let budget = (plan.population, plan.iterations);
            let observe = is_largest.then_some(&mut snaps);
            let fronts = run_all(raw, progress, case, &scenario, budget, observe);
            fronts.metrics(raw, case, "union", None, true);
            if is_largest {
                long_runs(plan, raw, progress, &scenario, case, &fronts, &snaps);
            }
            kept.insert((size.robots, seed), fronts.items);
        }
    }
    kept
}

/// The long NSGA-II runs at the largest size, the `union+long` metrics and the
/// hypervolume-against-evaluations curves.
fn long_runs(
    plan: &Plan,
    raw: &mut RawData,
    progress: &Progress,
    scenario: &Scenario,
    case: Case,
    fronts: &Fronts,
    snaps: &HashMap<String, Snapshots>,
) {
    let (size, seed) = (case.size, case.seed);
    let mut all = Fronts {
        items: fronts.items.clone(),
    };
    let mut long_snaps: HashMap<String, Snapshots> = HashMap::new();
    for profile in [Profile::Scaled, Profile::Paper] {
        let cfg = long_config(profile);
        let mut s = Snapshots {
            at: (0..=plan.long_generations).step_by(10).collect(),
            ..Snapshots::default()
        };
        let outcome = run(
            scenario,
            &cfg,
            plan.population,
            plan.long_generations,
            seed,
            &mut s,
        );
        progress.say(&format!(
            "long: {} robots, seed {seed}, {} ({} generations): {:.2} s, {} front points",
            size.robots,
            cfg.label,
            plan.long_generations,
            outcome.seconds,
            outcome.front.len()
        ));
        let id = run_id("long", size.robots, seed, &cfg.id);
        raw.runs
            .push(record(id.clone(), "long", size, seed, &cfg, &outcome));
        let p = points(&outcome);
        raw.fronts.push(FrontRecord {
            id: id.clone(),
            points: p.clone(),
        });
        long_snaps.insert(cfg.id.clone(), s);
        all.items.push((id, cfg, p));
    }
    let long = Case {
        experiment: "long",
        ..case
    };
    all.metrics(raw, long, "union+long", None, false);
    convergence(raw, case, &all.union(), [snaps, &long_snaps]);
}

/// The hypervolume-against-evaluations curves of the quality runs and the long
/// runs of one scenario, against the union of all their final fronts.
fn convergence(
    raw: &mut RawData,
    case: Case,
    reference: &[Point],
    snaps: [&HashMap<String, Snapshots>; 2],
) {
    let (size, seed) = (case.size, case.seed);
    let Some((ideal, nadir)) = crate::core::metrics::ideal_nadir(reference) else {
        return;
    };
    for (experiment, map) in ["quality", "long"].into_iter().zip(snaps) {
        let mut ids: Vec<&String> = map.keys().collect();
        ids.sort();
        for id in ids {
            let Some(s) = map.get(id) else { continue };
            for (iteration, evaluations, pts) in &s.taken {
                raw.convergence.push(ConvergenceRecord {
                    experiment: experiment.into(),
                    robots: size.robots,
                    seed,
                    config: id.clone(),
                    iteration: *iteration,
                    evaluations: *evaluations,
                    hypervolume: hypervolume(pts, &ideal, &nadir),
                    front_size: pts.len(),
                });
            }
        }
    }
}

/// Exact reference fronts: for each exact size and seed, the exact front, the
/// fronts of the six configurations (reused from the quality benchmark when the
/// size is one of its sizes, else run now) and their metrics against it.
pub fn exact(plan: &Plan, raw: &mut RawData, progress: &Progress, quality: &ScenarioFronts) {
    for &size in &plan.exact.sizes {
        let reuse = plan.quality_sizes.contains(&size);
        let n = if reuse {
            plan.seeds.len()
        } else {
            plan.exact.seeds_new
        };
        for &seed in plan.seeds.iter().take(n) {
            let case = Case {
                experiment: "exact",
                size,
                seed,
            };
            let reused = quality.get(&(size.robots, seed)).filter(|_| reuse);
            exact_case(plan, raw, progress, case, reused);
        }
    }
}

/// The exact front of one scenario against the six fronts (`reused`, else run
/// now).
fn exact_case(
    plan: &Plan,
    raw: &mut RawData,
    progress: &Progress,
    case: Case,
    reused: Option<&Vec<(String, Config, Vec<Point>)>>,
) {
    let (size, seed) = (case.size, case.seed);
    let scenario = generate(size.robots, seed, size.demand);
    let problem = problem_of(&scenario);
    progress.say(&format!(
        "exact: {} robots, seed {seed}: {} candidates, integer-programming sweep...",
        size.robots,
        problem.len()
    ));
    let result = proven_front(&problem, plan.exact.limit_seconds);
    let fronts = match reused {
        Some(items) => Fronts {
            items: items.clone(),
        },
        None => union_fronts(plan, raw, progress, case, &scenario),
    };
    let union = fronts.union();
    let mut rec = ExactRecord {
        robots: size.robots,
        demand: size.demand,
        seed,
        candidates: problem.len(),
        union_size: union.len(),
        ..ExactRecord::default()
    };
    match result {
        Ok(f) => {
            let pts = f.points();
            progress.say(&format!(
                "exact: {} robots, seed {seed}: {} points from {} integer programs in {:.1} s",
                size.robots,
                pts.len(),
                f.subproblems,
                f.seconds
            ));
            (rec.subproblems, rec.seconds) = (Some(f.subproblems), f.seconds);
            compare_exact(&mut rec, &problem, &union, &pts);
            fronts.metrics(raw, case, "exact", Some(&pts), false);
            raw.fronts.push(FrontRecord {
                id: format!("exact/{}/{seed}", size.robots),
                points: pts,
            });
        }
        Err(e) => {
            progress.say(&format!(
                "exact: {} robots, seed {seed}: failed: {e}",
                size.robots
            ));
            rec.error = Some(e.to_string());
        }
    }
    raw.exact.push(rec);
}

/// Runs the six configurations on a scenario and records their metrics against
/// the union of their fronts.
pub(super) fn union_fronts(
    plan: &Plan,
    raw: &mut RawData,
    progress: &Progress,
    case: Case,
    scenario: &Scenario,
) -> Fronts {
    let budget = (plan.population, plan.iterations);
    let f = run_all(raw, progress, case, scenario, budget, None);
    f.metrics(raw, case, "union", None, false);
    f
}

/// Why a scenario has no exact reference front.
#[derive(Debug, thiserror::Error)]
pub(super) enum NoReference {
    /// The sweep ran out of time: a front cut short is no reference.
    #[error("time limit of {limit:.0} s reached after {programs} integer programs")]
    Limit {
        /// The limit, seconds.
        limit: f64,
        /// Integer programs solved until then.
        programs: u64,
    },
    /// The exact method does not apply or failed.
    #[error(transparent)]
    Exact(#[from] ExactError),
}

/// The exact front of `problem` if the sweep finishes within `limit` seconds.
pub(super) fn proven_front(problem: &Problem, limit: f64) -> Result<ExactFront, NoReference> {
    let f = exact_front(problem, &ExactLimits::time(Duration::from_secs_f64(limit)))?;
    if f.optimal {
        Ok(f)
    } else {
        Err(NoReference::Limit {
            limit,
            programs: f.subproblems,
        })
    }
}

/// Fills `rec` with how the union of the six fronts stands to the exact front
/// `pts`, and (for enumerable instances) whether enumeration gives that front.
fn compare_exact(rec: &mut ExactRecord, problem: &Problem, union: &[Point], pts: &[Point]) {
    rec.front_size = Some(pts.len());
    rec.union_on_exact = union
        .iter()
        .filter(|u| pts.iter().any(|p| same_point(p, u)))
        .count();
    // The exact front is the one within the thresholds.
    rec.union_violations = union
        .iter()
        .filter(|u| problem.thresholds.violated(u).is_none())
        .filter(|u| !pts.iter().any(|p| weakly_dominates(p, u)))
        .count();
    if problem.len() <= crate::core::enumerate::MAX_CANDIDATES {
        rec.matches_enumeration = true_front(problem)
            .ok()
            .map(|e| same_front(&e.archive.points(), pts));
    }
}

/// Fig. 1: the fronts of every configuration at chosen iterations on one scenario,
/// with their hypervolume against the union of the final fronts.
pub fn fig1(plan: &Plan, raw: &mut RawData, progress: &Progress) {
    let fp = &plan.fig1;
    let seed = plan.seeds.first().copied().unwrap_or(1);
    let scenario = generate(fp.size.robots, seed, fp.size.demand);
    let mut taken: Vec<(Config, Snapshots)> = Vec::new();
    let mut finals: Vec<Vec<Point>> = Vec::new();
    for cfg in configs() {
        let mut s = Snapshots {
            at: fp.at.clone(),
            ..Snapshots::default()
        };
        let outcome = run(&scenario, &cfg, fp.population, fp.iterations, seed, &mut s);
        progress.say(&format!(
            "fig1: {} robots, population {}, {}: {:.2} s, {} front points",
            fp.size.robots,
            fp.population,
            cfg.label,
            outcome.seconds,
            outcome.front.len()
        ));
        raw.runs.push(record(
            run_id("fig1", fp.size.robots, seed, &cfg.id),
            "fig1",
            fp.size,
            seed,
            &cfg,
            &outcome,
        ));
        finals.push(points(&outcome));
        taken.push((cfg, s));
    }
    let refs: Vec<&[Point]> = finals.iter().map(Vec::as_slice).collect();
    let reference = reference_set(&refs);
    let bounds = crate::core::metrics::ideal_nadir(&reference);
    for (cfg, s) in taken {
        for (iteration, evaluations, pts) in s.taken {
            raw.snapshots.push(SnapshotRecord {
                config: cfg.id.clone(),
                robots: fp.size.robots,
                seed,
                iteration,
                evaluations,
                hypervolume: bounds.map_or(0.0, |(i, n)| hypervolume(&pts, &i, &n)),
                points: pts,
            });
        }
    }
}

/// The configurations of Fig. 2: the six, and QMOPSO in both profiles without the
/// filter.
pub fn scaling_configs() -> Vec<Config> {
    let mut c = configs();
    c.push(Config::new(Algorithm::Qmopso, Profile::Scaled).unfiltered());
    c.push(Config::new(Algorithm::Qmopso, Profile::Paper).unfiltered());
    c
}

/// Figs. 2 and 4: processing time (and filtering time) against the fleet size.
pub fn scaling(plan: &Plan, raw: &mut RawData, progress: &Progress) {
    for &size in &plan.scaling_sizes {
        for &seed in &plan.timing_seeds {
            let scenario = generate(size.robots, seed, size.demand);
            for repeat in 0..plan.timing_repeats.max(1) {
                // Each cycle starts at another configuration, so no configuration
                // always runs right after the same one (warm caches, a core that
                // has just sped up).
                let mut cycle = scaling_configs();
                let n = cycle.len();
                cycle.rotate_left(repeat % n.max(1));
                for cfg in cycle {
                    let (outcome, cpu) = timed(|| {
                        run(
                            &scenario,
                            &cfg,
                            plan.population,
                            plan.iterations,
                            seed,
                            &mut crate::core::optimizer::NoObserver,
                        )
                    });
                    progress.say(&format!(
                        "scaling: {} robots, seed {seed}, run {}, {}: {:.3} s",
                        size.robots,
                        repeat + 1,
                        cfg.label,
                        outcome.seconds
                    ));
                    let id = repeated(run_id("scaling", size.robots, seed, &cfg.id), repeat);
                    let mut r = record(id, "scaling", size, seed, &cfg, &outcome);
                    r.repeat = repeat;
                    r.cpu_seconds = cpu;
                    raw.runs.push(r);
                }
            }
        }
    }
}

/// Fig. 3: the feasibility check against the repository update, for several
/// population sizes (QMOPSO in both profiles).
pub fn popsize(plan: &Plan, raw: &mut RawData, progress: &Progress) {
    let size = plan.popsize_size;
    for &population in &plan.populations {
        for &seed in &plan.timing_seeds {
            let scenario = generate(size.robots, seed, size.demand);
            for (repeat, profile) in (0..plan.timing_repeats.max(1))
                .flat_map(|k| [(k, Profile::Scaled), (k, Profile::Paper)])
            {
                let cfg = Config::new(Algorithm::Qmopso, profile);
                let outcome = run(
                    &scenario,
                    &cfg,
                    population,
                    plan.iterations,
                    seed,
                    &mut crate::core::optimizer::NoObserver,
                );
                progress.say(&format!(
                    "popsize: {} robots, population {population}, seed {seed}, run {}, {}: {:.3} s",
                    size.robots,
                    repeat + 1,
                    cfg.label,
                    outcome.seconds
                ));
                let id = format!(
                    "{}/p{population}",
                    run_id("popsize", size.robots, seed, &cfg.id)
                );
                let mut r = record(repeated(id, repeat), "popsize", size, seed, &cfg, &outcome);
                r.repeat = repeat;
                raw.runs.push(r);
            }
        }
    }
}
