//! QMOPSO: the quantum-bit multi-objective particle swarm of the paper (section IV.B,
//! Algorithm 2), in two profiles.
//!
//! Each particle has a quantum velocity vector `V` (eq. 17) and a discrete position
//! `p` (eq. 18): bit `j` is 1 when `rand > v_j` (eqs. 19-20). The velocity update is
//! eq. 21 with the local and global bests mapped by eqs. 22-23:
//! `V(t+1) = w V(t) + c1 (alpha p_lb + beta (1 - p_lb)) + c2 (alpha p_gb + beta (1 - p_gb))`.
//! Positions are evaluated, offered to the repository REP (constraint domination),
//! local bests are replaced unless the memory dominates the new position, and the
//! global best is taken from REP by PROMETHEE II ranking.
//!
//! # `paper` profile
//! Table I's parameters and nothing else: `V ~ U[0, 1]` at start (dense, every bit),
//! the global best is REP's top-ranked coalition under the task's criteria weights.
//! With `w + c1 + c2 = 1`, a bit whose two bests hold 0 converges to `v = beta`, so it
//! is 1 with probability `1 - beta = alpha = 0.3`: at 10,000 candidates each particle
//! keeps about 3,000 robots and nothing within `max_robots` can appear. The profile
//! stays faithful so the evaluation can show it.
//!
//! # `scaled` profile (the default)
//! The same update family, made to work from 10 to 10,000+ candidates:
//! - **alpha tied to the problem size.** `alpha_s = explore / n` (at most Table I's
//!   alpha) and `beta_s = 1 - alpha_s`, so a bit both of whose bests hold 0 is 1 with
//!   probability `alpha_s`: about `explore` (default 2) fresh random robots per
//!   particle and iteration, whatever n is. The bits held by a best keep the eq. 21
//!   dynamics unchanged (with `alpha_s` near 0: kept with probability about 1 when
//!   both bests hold them, about 1/2 when only the global best does, 1/4 to 1/3 when
//!   only the local best does).
//! - **Sparse velocity, exactly.** Since `w + c1 + c2 = 1`, `v = beta_s` is the fixed
//!   point of every bit both of whose bests are 0, and the initial velocity is set to
//!   it. A particle stores only the bits whose velocity differs from `beta_s` or whose
//!   bests hold them (a few dozen); the others are drawn together by geometric
//!   skipping (`O(n alpha_s)`). A velocity that returns to within 1e-6 of `beta_s` is
//!   stored no more (changing that bit's probability by at most 1e-6).
//! - **Sparse initialization** ([`crate::core::optimizer::scaled_init`]): bits are 1
//!   with probability about 1.5 times the estimated coalition size over n.
//! - **Global best per preference class.** Particles are spread over preference
//!   classes (weight vectors on time, cost, robots); each class takes as global best
//!   REP's top PROMETHEE II coalition under its own weights, so the swarm is pulled
//!   towards the whole front instead of one corner of it.
//! - **Repair** (gives up nothing: it only adds members): an infeasible position gets
//!   members added, each the best of a few random draws from its class's pool of
//!   useful candidates (largest cover of the missing requirement per unit of
//!   badness), until it is feasible or holds `max_robots` members.
//! - **Trim** (exact improvement): a feasible position loses every member whose
//!   removal keeps it feasible, worst first for its class. The trimmed coalition has
//!   fewer robots and no more cost or time, so it weakly dominates the untrimmed one:
//!   nothing on the Pareto front is lost.
//!
//! Repair and trim make single-member feasibility checks from running sums; they are
//! timed as `repair` and not counted as evaluations (each particle is still evaluated
//! once per iteration, `population x (iterations + 1)` in all).
//!
//! # Threads and reproducibility
//! Every particle update draws one seed, in particle order, from the run's seeded
//! generator; its new position, repair, trim and evaluation use only that seed, the
//! previous iteration's state and the global bests fixed at the start of the step.
//! The particles are therefore updated in chunks on the run's threads
//! ([`Ctx::for_chunks`]) and offered to REP in particle order afterwards: the front
//! is the same for any number of threads (tested). The dense pass of the paper
//! profile and the capability sums are also compiled for AVX2 and chosen at run
//! time, with the same operations in the same order (identical results); dense
//! coalitions' sums come from bit planes when the capabilities are small integers
//! (exact, see `Problem::add_rows`).
use super::evaluator::Evaluator;
use super::optimizer::{draw_initial, for_each_geometric, Ctx, Init, Optimizer};
use super::problem::{compare, Cmp, Evaluation, Problem, CAP_TOL};
use super::promethee;
use super::teams::{TeamState, Teams};
use rand::Rng as _;
use std::time::Instant;

/// The PSO constants of eqs. 21-23.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PsoParams {
    /// Inertia `w`.
    pub w: f64,
    /// Cognitive weight `c1`.
    pub c1: f64,
    /// Social weight `c2`.
    pub c2: f64,
    /// `alpha` of eqs. 22-23.
    pub alpha: f64,
    /// `beta` of eqs. 22-23 (`alpha + beta = 1`).
    pub beta: f64,
}

impl Default for PsoParams {
    /// Table I: w 0.25, c1 0.25, c2 0.5, alpha 0.3, beta 0.7.
    fn default() -> Self {
        PsoParams {
            w: 0.25,
            c1: 0.25,
            c2: 0.5,
            alpha: 0.3,
            beta: 0.7,
        }
    }
}

/// Options of the scaled profile.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ScaledOptions {
    /// Expected number of fresh random members per particle and iteration
    /// (`alpha_s * n`).
    pub explore: f64,
    /// Repair infeasible positions.
    pub repair: bool,
    /// Trim redundant members of feasible positions.
    pub trim: bool,
    /// Number of preference classes.
    pub classes: usize,
    /// Size of each class's candidate pool for repair.
    pub pool: usize,
    /// Random draws per repair addition.
    pub draws: usize,
}

impl Default for ScaledOptions {
    fn default() -> Self {
        ScaledOptions {
            explore: 2.0,
            repair: true,
            trim: true,
            classes: 8,
            pool: 256,
            draws: 4,
        }
    }
}

/// Which QMOPSO.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Variant {
    /// Table I, nothing else.
    Paper,
    /// Made to scale (see the module docs).
    Scaled(ScaledOptions),
}

/// Velocity state of a particle.
#[derive(Debug, Clone)]
enum Velocity {
    /// Every bit's `v` (paper profile).
    Dense(Vec<f32>),
    /// Sorted `(bit, v)` for the bits away from `beta_s` or held by a best.
    Sparse(Vec<(u32, f64)>),
}

/// A coalition with known teams (sorted members, a team each) and the teams'
/// balance they leave (see [`Teams::start_from`]).
#[derive(Debug, Clone, Copy)]
struct Known<'a> {
    members: &'a [u32],
    teams: &'a [u16],
    balance: &'a [f64],
}

#[derive(Debug, Clone)]
struct Particle {
    velocity: Velocity,
    position: Vec<u32>,
    local_best: Vec<u32>,
    /// The team of every member of `local_best` when it was feasible with a
    /// team witness (coverage `subtasks`), else empty: the next team-wise
    /// repair starts the members it shares from there.
    local_teams: Vec<u16>,
    /// With `local_teams`: the teams' balance they leave.
    local_balance: Vec<f64>,
    local_eval: Evaluation,
    class: usize,
    /// This update's seed, drawn in particle order from the run's generator: a
    /// particle's update depends on nothing else random, so the run is the same
    /// whatever the number of threads.
    seed: u64,
    /// The evaluation of `position` in this update.
    eval: Evaluation,
    /// The repair left `position` feasible: with its teams as witness in
    /// coverage `subtasks` (its evaluation needs no assignment search), by the
    /// evaluation's own check on its sums in coverage `task`.
    witness: bool,
    /// With `witness`: the team of every member of `position` (else empty).
    teams: Vec<u16>,
    /// With `teams`: the teams' balance they leave.
    balance: Vec<f64>,
}

/// Chunks of particles per thread in a step (see `Qmopso::update_particles`).
const CHUNKS_PER_THREAD: usize = 5;

/// The scratch space and accumulated timings of one worker (thread) of a step.
#[derive(Debug, Clone, Default)]
struct Worker {
    improve_seeds: Vec<u64>,
    sums: Vec<f64>,
    deficit: Vec<f64>,
    slack: Vec<f64>,
    buf_v: Vec<(u32, f64)>,
    fresh: Vec<u32>,
    keys: Vec<(u64, u32)>,
    teams: TeamState,
    /// Counts, times and evaluates this worker's coalitions; its scratch also
    /// serves repair and trim.
    evaluator: Evaluator,
    evals: Vec<Evaluation>,
}

/// What every worker of a step reads.
struct Shared<'a> {
    problem: &'a Problem,
    variant: Variant,
    w: f64,
    alpha: f64,
    beta: f64,
    /// The additive part of eq. 21, see [`Qmopso::additive`].
    add: [f64; 4],
    global: &'a [Vec<u32>],
    gb_bits: &'a [f32],
    pools: &'a [Vec<u32>],
    badness: &'a [Vec<f64>],
    inv_req: &'a [f64],
}

/// The QMOPSO optimizer.
#[derive(Debug, Clone)]
pub struct Qmopso {
    params: PsoParams,
    variant: Variant,
    population: usize,
    init: Init,
    criteria: [f64; 3],
    particles: Vec<Particle>,
    // Scaled-profile state.
    classes: Vec<[f64; 3]>,
    pools: Vec<Vec<u32>>,
    badness: Vec<Vec<f64>>,
    global: Vec<Vec<u32>>,
    global_version: u64,
    gb_bits: Vec<f32>,
    /// `1 / requirement` of every extended column with a positive requirement, else 0.
    inv_req: Vec<f64>,
    workers: Vec<Worker>,
}

impl Qmopso {
    /// A QMOPSO with the given constants, profile, population size and
    /// initialization; `criteria` are the task's PROMETHEE weights (time, cost,
    /// robots) used for the paper profile's global best.
    pub fn new(
        params: PsoParams,
        variant: Variant,
        population: usize,
        init: Init,
        criteria: [f64; 3],
    ) -> Self {
        Qmopso {
            params,
            variant,
            population: population.max(1),
            init,
            criteria,
            particles: Vec::new(),
            classes: Vec::new(),
            pools: Vec::new(),
            badness: Vec::new(),
            global: Vec::new(),
            global_version: u64::MAX,
            gb_bits: Vec::new(),
            inv_req: Vec::new(),
            workers: Vec::new(),
        }
    }

    /// `(alpha, beta)` in force: Table I's, or the scaled profile's size-tied pair.
    fn alpha_beta(&self, n: usize) -> (f64, f64) {
        match self.variant {
            Variant::Paper => (self.params.alpha, self.params.beta),
            Variant::Scaled(o) => {
                let a = (o.explore / n.max(1) as f64).min(self.params.alpha);
                (a, 1.0 - a)
            }
        }
    }

    /// The additive part of eq. 21 for the four (local best bit, global best bit)
    /// cases, indexed `2 * lb + gb`.
    fn additive(&self, alpha: f64, beta: f64) -> [f64; 4] {
        let p = &self.params;
        let m = |bit: f64| alpha * bit + beta * (1.0 - bit);
        [
            p.c1 * m(0.0) + p.c2 * m(0.0),
            p.c1 * m(0.0) + p.c2 * m(1.0),
            p.c1 * m(1.0) + p.c2 * m(0.0),
            p.c1 * m(1.0) + p.c2 * m(1.0),
        ]
    }

    fn setup_classes(&mut self, ctx: &Ctx<'_>, opts: &ScaledOptions) {
        let problem = ctx.problem;
        let k = opts.classes.max(1);
        let base: [[f64; 3]; 8] = [
            [1.0, 0.0, 0.0],
            [0.0, 1.0, 0.0],
            [0.0, 0.0, 1.0],
            [0.5, 0.5, 0.0],
            [0.5, 0.0, 0.5],
            [0.0, 0.5, 0.5],
            [1.0 / 3.0, 1.0 / 3.0, 1.0 / 3.0],
            [0.6, 0.2, 0.2],
        ];
        self.classes = (0..k).map(|i| base[i % base.len()]).collect();
        let n = problem.len();
        let largest = |f: &dyn Fn(usize) -> f64| (0..n).map(f).fold(0.0, f64::max).max(1e-12);
        let tmax = largest(&|i| problem.time_of(i));
        let cmax = largest(&|i| problem.cost_of(i));
        let req = problem.ext_requirement();
        let pos = problem.ext_positive();
        self.inv_req = (0..problem.ext_width())
            .map(|c| if pos.contains(&c) { 1.0 / req[c] } else { 0.0 })
            .collect();
        let usefulness: Vec<f64> = (0..n)
            .map(|i| {
                let row = problem.ext_row(i);
                pos.iter()
                    .map(|&c| row[c].min(req[c]) / req[c])
                    .sum::<f64>()
            })
            .collect();
        // Each class's badness and pool, the classes on the run's threads.
        let mut classes: Vec<([f64; 3], Vec<f64>, Vec<u32>)> = self
            .classes
            .iter()
            .map(|&lam| (lam, Vec::new(), Vec::new()))
            .collect();
        let mut workers = vec![(); ctx.threads()];
        ctx.for_chunks(&mut classes, &mut workers, |_, chunk| {
            for (lam, bad, pool) in chunk.iter_mut() {
                *bad = (0..n)
                    .map(|i| {
                        lam[0] * problem.time_of(i) / tmax
                            + lam[1] * problem.cost_of(i) / cmax
                            + lam[2] * 0.5
                            + 1e-3
                    })
                    .collect();
                *pool = class_pool(&usefulness, bad, opts.pool);
            }
        });
        self.badness.clear();
        self.pools.clear();
        for (_, bad, pool) in classes {
            self.badness.push(bad);
            self.pools.push(pool);
        }
    }

    /// Global bests: the paper profile's single top-ranked REP coalition under the
    /// task's weights, or one per preference class. Recomputed only when REP changed.
    fn update_global(&mut self, ctx: &mut Ctx<'_>) {
        let version = ctx.archive.version();
        if version == self.global_version && !self.global.is_empty() {
            return;
        }
        let t = Instant::now();
        self.global_version = version;
        let weights: Vec<[f64; 3]> = match self.variant {
            Variant::Paper => vec![self.criteria],
            Variant::Scaled(_) => self.classes.clone(),
        };
        self.global.clear();
        let entries = ctx.archive.entries();
        for w in &weights {
            let best = if entries.is_empty() {
                ctx.archive.best_infeasible().map(|e| e.members.clone())
            } else {
                let points: Vec<_> = entries.iter().map(|e| e.eval.point).collect();
                let pick = best_by_flow(&points, *w);
                pick.map(|i| entries[i].members.clone())
            };
            self.global.push(best.unwrap_or_default());
        }
        ctx.add_ranking_time(t.elapsed().as_secs_f64());
    }
}

/// A class's pool: the `size` candidates of best usefulness per unit of
/// `badness` (ties by index), in index order.
fn class_pool(usefulness: &[f64], badness: &[f64], size: usize) -> Vec<u32> {
    let mut scored: Vec<(f64, u32)> = (0..usefulness.len() as u32)
        .filter(|&i| usefulness[i as usize] > 0.0)
        .map(|i| (usefulness[i as usize] / badness[i as usize], i))
        .collect();
    let p = size.min(scored.len());
    if p > 0 && p < scored.len() {
        scored.select_nth_unstable_by(p - 1, |a, b| b.0.total_cmp(&a.0).then(a.1.cmp(&b.1)));
        scored.truncate(p);
    }
    let mut pool: Vec<u32> = scored.into_iter().map(|(_, i)| i).collect();
    // In index order, whatever order the selection left.
    pool.sort_unstable();
    pool
}

impl Worker {
    /// One particle's new position from its velocity and bests (eqs. 19-23).
    fn update_position(&mut self, sh: &Shared<'_>, p: &mut Particle, draw: &mut WyRand) {
        match &mut p.velocity {
            Velocity::Dense(v) => {
                // Dense (paper profile): a branch-free loop over every bit with the
                // bit masks of the global and local bests.
                // Eq. 21 with eqs. 22-23 folded in: v' = w v + a0 + kl p_lb + kg p_gb,
                // eqs. 19-20 with a counter-based uniform per bit, and the members.
                let (a0, kl, kg) = (
                    sh.add[0] as f32,
                    (sh.add[2] - sh.add[0]) as f32,
                    (sh.add[1] - sh.add[0]) as f32,
                );
                p.position.clear();
                dense_pass(
                    v,
                    &p.local_best,
                    sh.gb_bits,
                    &mut p.position,
                    [sh.w as f32, a0, kl, kg],
                    draw.next() as u32,
                );
            }
            Velocity::Sparse(active) => {
                let gb = (sh.global.get(p.class).or(sh.global.first()))
                    .map(Vec::as_slice)
                    .unwrap_or(&[]);
                let bests = (p.local_best.as_slice(), gb);
                self.merge_bests(sh, active, bests, &mut p.position, draw);
                self.draw_fresh(sh, active, bests, draw);
                std::mem::swap(active, &mut self.buf_v);
                merge_into(&mut p.position, &self.fresh);
            }
        }
    }

    /// The sparse update of the stored bits and the bits of the local and global
    /// best (one merge, all sorted): their new `v` into `self.buf_v` (those away
    /// from `beta_s` or held by a best), the ones drawn 1 into `position`. Every
    /// other bit sits at `v = beta_s`.
    fn merge_bests(
        &mut self,
        sh: &Shared<'_>,
        active: &[(u32, f64)],
        (lb, gb): (&[u32], &[u32]),
        position: &mut Vec<u32>,
        draw: &mut WyRand,
    ) {
        let (w, beta, add) = (sh.w, sh.beta, sh.add);
        self.buf_v.clear();
        position.clear();
        let (mut ia, mut il, mut ig) = (0, 0, 0);
        loop {
            let ja = active.get(ia).map_or(u32::MAX, |x| x.0);
            let jl = lb.get(il).copied().unwrap_or(u32::MAX);
            let jg = gb.get(ig).copied().unwrap_or(u32::MAX);
            let j = ja.min(jl).min(jg);
            if j == u32::MAX {
                break;
            }
            let v_old = if ja == j {
                ia += 1;
                active[ia - 1].1
            } else {
                beta
            };
            let l = jl == j;
            il += l as usize;
            let g = jg == j;
            ig += g as usize;
            let vj = w * v_old + add[2 * l as usize + g as usize];
            if draw.unit() > vj {
                position.push(j);
            }
            if l || g || (vj - beta).abs() > SNAP {
                self.buf_v.push((j, vj));
            }
        }
    }

    /// The bits at `v = beta_s` are 1 with probability `alpha_s` each: the fresh
    /// ones not decided by [`Worker::merge_bests`] (in none of the three lists)
    /// into `self.fresh`.
    fn draw_fresh(
        &mut self,
        sh: &Shared<'_>,
        old: &[(u32, f64)],
        (lb, gb): (&[u32], &[u32]),
        draw: &mut WyRand,
    ) {
        self.fresh.clear();
        if sh.alpha > 0.0 {
            let fresh = &mut self.fresh;
            for_each_geometric(sh.problem.len(), (1.0 - sh.alpha).ln(), draw, |j| {
                let j = j as u32;
                if old.binary_search_by_key(&j, |x| x.0).is_err()
                    && lb.binary_search(&j).is_err()
                    && gb.binary_search(&j).is_err()
                {
                    fresh.push(j);
                }
            });
        }
    }

    /// A chunk of particles: new positions, then (scaled profile) repair and trim,
    /// then evaluation; the phases are timed once per chunk.
    /// With `moved` false (the initial population) the positions stay as drawn
    /// and the particles' seeds go to the repair and trim directly.
    fn update_chunk(&mut self, sh: &Shared<'_>, chunk: &mut [Particle], moved: bool) {
        let improve = match sh.variant {
            Variant::Scaled(o) if o.repair || o.trim => Some(o),
            _ => None,
        };
        let mut seeds = std::mem::take(&mut self.improve_seeds);
        seeds.clear();
        for p in chunk.iter_mut() {
            if moved {
                let mut draw = WyRand::new(p.seed);
                self.update_position(sh, p, &mut draw);
                seeds.push(draw.next());
            } else {
                seeds.push(p.seed);
            }
        }
        if let Some(opts) = improve {
            let t = Instant::now();
            let teamwise = sh
                .problem
                .team_rules()
                .is_some_and(|t| !t.has_different_constraints());
            for (p, &seed) in chunk.iter_mut().zip(&seeds) {
                let mut position = std::mem::take(&mut p.position);
                p.teams.clear();
                p.balance.clear();
                p.witness = if teamwise {
                    let known = Known {
                        members: &p.local_best,
                        teams: &p.local_teams,
                        balance: &p.local_balance,
                    };
                    let witness = (&mut p.teams, &mut p.balance);
                    let imp = Improve::new(sh, p.class, &opts);
                    self.improve_teams(&imp, seed, &mut position, known, witness)
                } else {
                    // Coverage `task` only: there the check is the evaluation's.
                    let imp = Improve::new(sh, p.class, &opts);
                    let known = self.improve(&imp, seed, &mut position);
                    known && sh.problem.team_rules().is_none()
                };
                p.position = position;
            }
            self.evaluator.timings.repair += t.elapsed().as_secs_f64();
        }
        self.improve_seeds = seeds;
        self.evaluate_chunk(sh.problem, chunk);
    }

    /// Evaluates the particles' positions into their `eval` (timed once). A
    /// position with a team witness is feasible: only its objectives are computed.
    fn evaluate_chunk(&mut self, problem: &Problem, chunk: &mut [Particle]) {
        self.evaluator.evaluate_batch_with(
            problem,
            chunk.iter().map(|p| (p.position.as_slice(), p.witness)),
            &mut self.evals,
        );
        for (p, e) in chunk.iter_mut().zip(&self.evals) {
            p.eval = *e;
            p.witness = false;
        }
    }

    /// [`Worker::improve`] in coverage `subtasks`: the members keep a team each
    /// ([`TeamState`]: those of the particle's local best, when it was feasible,
    /// in their team there, about 80% of a drawn position at 10,000 robots; the
    /// others, or all of them without such a best, by the greedy assignment),
    /// the repair adds the draw
    /// that helps some team most per unit of badness to that team, and the trim
    /// drops, worst first, every member whose own team still covers its sub-task
    /// without it. True when every team covers its sub-task: the position is
    /// feasible, its teams the witness.
    fn improve_teams(
        &mut self,
        imp: &Improve<'_>,
        seed: u64,
        position: &mut Vec<u32>,
        known: Known<'_>,
        witness: (&mut Vec<u16>, &mut Vec<f64>),
    ) -> bool {
        let problem = imp.problem;
        let Some(teams) = problem.team_rules() else {
            return false;
        };
        let mut state = std::mem::take(&mut self.teams);
        let scratch = self.evaluator.scratch().teams_mut();
        // From the local best's teams where known (most members are in it),
        // else the greedy assignment.
        if !known.teams.is_empty() && known.teams.len() == known.members.len() {
            let known = (known.members, known.teams, known.balance);
            teams.start_from(problem, position, known, &mut state, scratch);
        } else {
            teams.start(problem, position, &mut state, scratch);
        }
        if imp.opts.repair && !imp.pool.is_empty() {
            let (mut draw, mut misses) = (WyRand::new(seed), 0);
            while state.members.len() < imp.cap && !teams.all_covered(&state) {
                let best = imp.best_team_draw(teams, &state, &mut draw);
                if let Some((i, t)) = best {
                    teams.add(i, t, problem.ext_row(i as usize), &mut state);
                }
                if missed(&mut misses, best.is_some()) {
                    break;
                }
            }
        }
        let covered = teams.all_covered(&state);
        if imp.opts.trim && covered {
            self.trim_teams(imp, teams, &mut state);
        }
        position.clear();
        position.extend(state.members.iter().map(|x| x.0));
        let feasible = covered && !position.is_empty();
        if feasible {
            witness.0.extend(state.members.iter().map(|x| x.1));
            witness.1.clone_from(state.balance());
        }
        self.teams = state;
        feasible
    }

    /// The team-wise trim: drops, worst first, every member whose own team
    /// still covers its sub-task without it. A member that is not spare now
    /// never is later (removals only raise its team's deficits): only the spare
    /// ones are ordered.
    fn trim_teams(&mut self, imp: &Improve<'_>, teams: &Teams, state: &mut TeamState) {
        let problem = imp.problem;
        self.keys.clear();
        self.keys.extend(
            (state.members.iter())
                .filter(|&&(m, t)| teams.is_spare(t, problem.ext_row(m as usize), state))
                .map(|&(m, _)| (u64::MAX - imp.bad[m as usize].to_bits(), m)),
        );
        self.keys.sort_unstable();
        for &(_, m) in &self.keys {
            if state.members.len() <= 1 {
                break;
            }
            teams.remove_if_spare(m, problem.ext_row(m as usize), state);
        }
    }

    /// Repair then trim a position in place (scaled profile). All checks run on
    /// running extended sums (`Problem::ext_row`): per-column deficits for the repair
    /// gains, per-column slack for the trim, both branch-free over the row. True
    /// when the position is feasible (decided by the same check the evaluation
    /// makes; the trim keeps it so), which the evaluation then need not repeat.
    fn improve(&mut self, imp: &Improve<'_>, seed: u64, position: &mut Vec<u32>) -> bool {
        let problem = imp.problem;
        let (ew, req, inv) = (problem.ext_width(), problem.ext_requirement(), imp.inv);
        self.sums.clear();
        self.sums.resize(ew, 0.0);
        problem.add_rows(position, &mut self.sums);
        self.deficit.clear();
        self.deficit.extend((0..ew).map(|c| {
            if inv[c] > 0.0 {
                (req[c] - self.sums[c]).max(0.0)
            } else {
                0.0
            }
        }));
        if imp.opts.repair && !imp.pool.is_empty() {
            self.repair(imp, seed, position);
        }
        let feasible = !position.is_empty()
            && !unmet(&self.deficit)
            && problem.feasible_from_sums(&self.sums, position, self.evaluator.scratch());
        if imp.opts.trim && feasible {
            self.trim(imp, position);
        }
        feasible
    }

    /// The repair of [`Worker::improve`]: while the position is short and below
    /// the cap, adds the best of `draws` pool draws by covered deficit per unit of
    /// badness.
    fn repair(&mut self, imp: &Improve<'_>, seed: u64, position: &mut Vec<u32>) {
        let problem = imp.problem;
        let scratch = self.evaluator.scratch();
        let (mut draw, mut misses) = (WyRand::new(seed), 0);
        while position.len() < imp.cap {
            let short = unmet(&self.deficit);
            if !short && problem.feasible_from_sums(&self.sums, position, scratch) {
                break;
            }
            let best = imp.best_draw(position, &self.deficit, short, &mut draw);
            if let Some(i) = best {
                let at = position.binary_search(&i).unwrap_or_else(|e| e);
                position.insert(at, i);
                let row = problem.ext_row(i as usize);
                for (c, &x) in row.iter().enumerate() {
                    self.sums[c] += x;
                    self.deficit[c] = (self.deficit[c] - x).max(0.0);
                }
            }
            if missed(&mut misses, best.is_some()) {
                break;
            }
        }
    }

    /// The trim of [`Worker::improve`]: drops members, worst first, while every
    /// column keeps its requirement (and, with `different` constraints or teams,
    /// the position stays feasible).
    fn trim(&mut self, imp: &Improve<'_>, position: &mut Vec<u32>) {
        let problem = imp.problem;
        let (req, inv) = (problem.ext_requirement(), imp.inv);
        let scratch = self.evaluator.scratch();
        // slack[c]: how much column c may lose (infinite where nothing is required).
        let slack = &mut self.slack;
        slack.clear();
        slack.extend((0..problem.ext_width()).map(|c| {
            if inv[c] > 0.0 {
                self.sums[c] - req[c] + CAP_TOL
            } else {
                f64::INFINITY
            }
        }));
        let fits = |row: &[f64], slack: &[f64]| {
            row.iter().zip(slack).fold(true, |ok, (r, s)| ok & (r <= s))
        };
        // A member that cannot leave now never can later (slack only falls), so only
        // the removable ones are ordered, worst first.
        // Sort keys: badness is positive and finite, so its bits order like its
        // value; worst first, ties by index.
        self.keys.clear();
        self.keys.extend(
            (position.iter().copied())
                .filter(|&m| fits(problem.ext_row(m as usize), slack))
                .map(|m| (u64::MAX - imp.bad[m as usize].to_bits(), m)),
        );
        self.keys.sort_unstable();
        let has_diff = problem.needs_member_check();
        for &(_, m) in &self.keys {
            let row = problem.ext_row(m as usize);
            if position.len() <= 1 || !fits(row, slack) {
                continue;
            }
            let Ok(at) = position.binary_search(&m) else {
                continue;
            };
            position.remove(at);
            for (s, r) in self.sums.iter_mut().zip(row) {
                *s -= r;
            }
            if has_diff && !problem.feasible_from_sums(&self.sums, position, scratch) {
                position.insert(at, m);
                for (s, r) in self.sums.iter_mut().zip(row) {
                    *s += r;
                }
                continue;
            }
            for (s, r) in slack.iter_mut().zip(row) {
                *s -= r;
            }
        }
    }
}

/// Counts a repair draw that found nothing (`found` false; a find resets the
/// count): true at the third miss in a row, when the repair stops.
fn missed(misses: &mut u32, found: bool) -> bool {
    *misses = if found { 0 } else { *misses + 1 };
    *misses >= 3
}

/// A deficit is still unmet.
fn unmet(deficit: &[f64]) -> bool {
    deficit.iter().any(|&x| x > CAP_TOL)
}

/// What one particle's repair and trim read: its class's pool and badness, the
/// options and the size cap.
struct Improve<'a> {
    problem: &'a Problem,
    pool: &'a [u32],
    bad: &'a [f64],
    inv: &'a [f64],
    opts: &'a ScaledOptions,
    cap: usize,
}

impl<'a> Improve<'a> {
    fn new(sh: &Shared<'a>, class: usize, opts: &'a ScaledOptions) -> Self {
        let problem = sh.problem;
        Improve {
            problem,
            pool: &sh.pools[class],
            bad: &sh.badness[class],
            inv: sh.inv_req,
            opts,
            cap: problem.thresholds.max_robots.min(problem.len()),
        }
    }

    /// The best of `draws` pool draws not in the position by the deficit it
    /// covers (relative to the requirement) per unit of badness; with only
    /// `different` constraints left unmet (not `short`), any member may help.
    fn best_draw(
        &self,
        position: &[u32],
        deficit: &[f64],
        short: bool,
        draw: &mut WyRand,
    ) -> Option<u32> {
        let mut best: Option<(u32, f64)> = None;
        for _ in 0..self.opts.draws {
            let i = self.pool[draw.below(self.pool.len())];
            if position.binary_search(&i).is_ok() {
                continue;
            }
            let row = self.problem.ext_row(i as usize);
            let mut gain = 0.0;
            for c in 0..row.len() {
                gain += row[c].min(deficit[c]) * self.inv[c];
            }
            if !short {
                gain += 1e-6;
            }
            let score = gain / self.bad[i as usize];
            if gain > 0.0 && best.is_none_or(|(_, s)| score > s) {
                best = Some((i, score));
            }
        }
        best.map(|b| b.0)
    }

    /// The best of `draws` pool draws not in the teams by the help to its best
    /// team per unit of badness, with that team.
    fn best_team_draw(
        &self,
        teams: &Teams,
        state: &TeamState,
        draw: &mut WyRand,
    ) -> Option<(u32, u16)> {
        let mut best: Option<(u32, u16, f64)> = None;
        for _ in 0..self.opts.draws {
            let i = self.pool[draw.below(self.pool.len())];
            if state.members.binary_search_by_key(&i, |x| x.0).is_ok() {
                continue;
            }
            let (t, gain) = teams.best_for(self.problem.ext_row(i as usize), state);
            let score = gain / self.bad[i as usize];
            if gain > 0.0 && best.is_none_or(|(_, _, s)| score > s) {
                best = Some((i, t, score));
            }
        }
        best.map(|(i, t, _)| (i, t))
    }
}

/// Eq. 21 and eqs. 19-20 over every bit of a dense particle, then the members
/// (the indices of the 1 bits, in order) appended to `idx`; `lb` is the local
/// best (sorted members), `gb` the global best as 0/1 per bit. `k` is
/// `[w, a0, kl, kg]` of `v' = w v + a0 + kl p_lb + kg p_gb`. On x86-64 CPUs with
/// AVX2 the same code is compiled for AVX2 and chosen at run time: the operations
/// and their order are the same (no fused multiply-add), so the results are
/// identical on every CPU.
fn dense_pass(v: &mut [f32], lb: &[u32], gb: &[f32], idx: &mut Vec<u32>, k: [f32; 4], key: u32) {
    #[cfg(target_arch = "x86_64")]
    {
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: the CPU supports AVX2, checked just above.
            unsafe { dense_pass_avx2(v, lb, gb, idx, k, key) };
            return;
        }
    }
    dense_pass_body(v, lb, gb, idx, k, key)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn dense_pass_avx2(
    v: &mut [f32],
    lb: &[u32],
    gb: &[f32],
    idx: &mut Vec<u32>,
    k: [f32; 4],
    key: u32,
) {
    dense_pass_body(v, lb, gb, idx, k, key)
}

#[inline(always)]
fn dense_pass_body(
    v: &mut [f32],
    lb: &[u32],
    gb: &[f32],
    idx: &mut Vec<u32>,
    k: [f32; 4],
    key: u32,
) {
    let [w, a0, kl, kg] = k;
    // v' = ((w v + a0) + kl p_lb) + kg p_gb, in three passes: every bit, the local
    // best's bits (adding kl * 0 elsewhere changes nothing), every bit again.
    for vj in v.iter_mut() {
        *vj = w * *vj + a0;
    }
    for &j in lb {
        if let Some(vj) = v.get_mut(j as usize) {
            *vj += kl;
        }
    }
    for ((vb, gbb), start) in v
        .chunks_mut(DENSE_BLOCK)
        .zip(gb.chunks(DENSE_BLOCK))
        .zip((0u32..).step_by(DENSE_BLOCK))
    {
        let mut ones = [0u8; DENSE_BLOCK];
        for (o, ((vj, &g), j)) in ones.iter_mut().zip(vb.iter_mut().zip(gbb).zip(start..)) {
            let nv = *vj + kg * g;
            *vj = nv;
            *o = u8::from(unit_hash(key, j) > nv);
        }
        // The members: the 0/1 flags packed into 64-bit words (eight flags at a
        // time by one multiplication: flag i of the eight lands on bit 56 + i and
        // nothing carries), then one step per 1. Flags past the last bit are 0.
        for (word, base) in ones.chunks_exact(64).zip((start..).step_by(64)) {
            let mut mask = 0u64;
            for (k, bytes) in word.chunks_exact(8).enumerate() {
                let b: [u8; 8] = bytes.try_into().unwrap_or([0; 8]);
                let packed = u64::from_le_bytes(b).wrapping_mul(0x0102_0408_1020_4080) >> 56;
                mask |= packed << (8 * k);
            }
            // Through a local buffer: no reload of the vector's length and
            // pointer per member.
            let mut buf = [0u32; 64];
            let mut len = 0;
            while mask != 0 {
                buf[len % 64] = base + mask.trailing_zeros();
                len += 1;
                mask &= mask - 1;
            }
            idx.extend_from_slice(&buf[..len.min(64)]);
        }
    }
}

/// Bits per block of [`dense_pass`] (the 0/1 flags of a block stay on the stack).
const DENSE_BLOCK: usize = 256;

/// Index of the alternative with the highest PROMETHEE II net flow under the spec's
/// V-shape preference (ties by the spec's rules on objectives).
fn best_by_flow(points: &[super::pareto::Point], weights: [f64; 3]) -> Option<usize> {
    let ids: Vec<Vec<String>> = vec![Vec::new(); points.len()];
    promethee::select(points, &ids, weights).ok().flatten()
}

/// A stored velocity within this of `beta_s` is dropped (the bit's probability of
/// being 1 changes by at most this much).
const SNAP: f64 = 1e-6;

/// A small, fast generator for the per-bit draws of a particle update (wyrand),
/// seeded from the run's generator at every particle update, so runs stay
/// reproducible.
struct WyRand(u64);

impl WyRand {
    fn new(seed: u64) -> Self {
        WyRand(seed)
    }

    /// Uniform in `0..n` (n > 0), by the multiply-shift method.
    #[inline]
    fn below(&mut self, n: usize) -> usize {
        ((self.unit() * n as f64) as usize).min(n - 1)
    }

    /// 64 random bits.
    #[inline]
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0xa076_1d64_78bd_642f);
        let t = u128::from(self.0) * u128::from(self.0 ^ 0xe703_7ed1_a0b4_28db);
        ((t >> 64) as u64) ^ (t as u64)
    }

    /// Uniform in [0, 1) with 53 random bits.
    #[inline]
    fn unit(&mut self) -> f64 {
        (self.next() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }
}

impl rand::RngCore for WyRand {
    fn next_u32(&mut self) -> u32 {
        (self.next() >> 32) as u32
    }

    fn next_u64(&mut self) -> u64 {
        self.next()
    }

    fn fill_bytes(&mut self, dest: &mut [u8]) {
        for chunk in dest.chunks_mut(8) {
            let b = self.next().to_le_bytes();
            chunk.copy_from_slice(&b[..chunk.len()]);
        }
    }

    fn try_fill_bytes(&mut self, dest: &mut [u8]) -> Result<(), rand::Error> {
        self.fill_bytes(dest);
        Ok(())
    }
}

/// A uniform in [0, 1) (24 bits) for bit `j` under `key`: murmur3's 32-bit
/// finalizer of `key ^ (j * golden ratio)`, a counter-based generator with no
/// state carried from bit to bit. The key is drawn from the run's seeded generator
/// for every particle update, so runs stay reproducible.
#[inline(always)]
fn unit_hash(key: u32, j: u32) -> f32 {
    let mut x = key ^ j.wrapping_mul(0x9e37_79b9);
    x ^= x >> 16;
    x = x.wrapping_mul(0x85eb_ca6b);
    x ^= x >> 13;
    x = x.wrapping_mul(0xc2b2_ae35);
    x ^= x >> 16;
    (x >> 8) as f32 * (1.0 / 16_777_216.0)
}

/// Merges the sorted `extra` (disjoint from `sorted`) into the sorted `sorted`.
fn merge_into(sorted: &mut Vec<u32>, extra: &[u32]) {
    if extra.is_empty() {
        return;
    }
    let old = std::mem::take(sorted);
    sorted.reserve(old.len() + extra.len());
    let (mut i, mut k) = (0, 0);
    while i < old.len() || k < extra.len() {
        if k == extra.len() || (i < old.len() && old[i] < extra[k]) {
            sorted.push(old[i]);
            i += 1;
        } else {
            sorted.push(extra[k]);
            k += 1;
        }
    }
}

impl Qmopso {
    /// Updates every particle (new position, repair and trim, evaluation) on the
    /// run's threads, one chunk of particles per worker, then offers the positions
    /// to REP in particle order and updates the local bests.
    fn update_particles(&mut self, ctx: &mut Ctx<'_>, particles: &mut [Particle], first: bool) {
        let n = ctx.problem.len();
        let (alpha, beta) = self.alpha_beta(n);
        let sh = Shared {
            problem: ctx.problem,
            variant: self.variant,
            w: self.params.w,
            alpha,
            beta,
            add: self.additive(alpha, beta),
            global: &self.global,
            gb_bits: &self.gb_bits,
            pools: &self.pools,
            badness: &self.badness,
            inv_req: &self.inv_req,
        };
        // Several chunks per thread: the thread that starts the step begins at
        // once and the others join as they wake, stealing what is left (one
        // chunk per thread left the step to one thread whenever the other woke
        // late).
        let threads = ctx.threads();
        let per_thread = if threads > 1 { CHUNKS_PER_THREAD } else { 1 };
        let k = (threads * per_thread).min(particles.len()).max(1);
        self.workers.resize_with(k, Worker::default);
        let mut workers = std::mem::take(&mut self.workers);
        ctx.for_chunks(particles, &mut workers, |wk, chunk| {
            wk.update_chunk(&sh, chunk, !first)
        });
        for wk in &mut workers {
            let done = std::mem::take(&mut wk.evaluator);
            ctx.evaluator.add_counted(done.evaluations, &done.timings);
            *wk.evaluator.scratch() = done.into_scratch();
        }
        self.workers = workers;
        ctx.offer_batch(
            particles
                .iter()
                .map(|p| (p.position.as_slice(), &p.eval, p.teams.as_slice())),
        );
        for p in particles.iter_mut() {
            // Keep the memory only when it dominates the new position.
            if first || compare(&p.local_eval, &p.eval) != Cmp::First {
                p.local_best.clone_from(&p.position);
                p.local_teams.clone_from(&p.teams);
                p.local_balance.clone_from(&p.balance);
                p.local_eval = p.eval;
            }
        }
    }
}

impl Optimizer for Qmopso {
    fn name(&self) -> &'static str {
        "qmopso"
    }

    fn initialize(&mut self, ctx: &mut Ctx<'_>) {
        let n = ctx.problem.len();
        if let Variant::Scaled(opts) = self.variant {
            self.setup_classes(ctx, &opts);
        }
        let (_, beta) = self.alpha_beta(n);
        let mut v = Vec::new();
        let mut particles = std::mem::take(&mut self.particles);
        particles.clear();
        for i in 0..self.population {
            let position = draw_initial(n, self.init, &mut ctx.rng, &mut v);
            let velocity = match self.variant {
                Variant::Paper => {
                    if v.is_empty() {
                        // Sparse init under the paper's update: start every bit at beta.
                        v.resize(n, beta);
                    }
                    Velocity::Dense(v.iter().map(|&x| x as f32).collect())
                }
                Variant::Scaled(_) => Velocity::Sparse(Vec::new()),
            };
            let class = if self.classes.is_empty() {
                0
            } else {
                i % self.classes.len()
            };
            particles.push(Particle {
                velocity,
                local_best: Vec::new(),
                local_teams: Vec::new(),
                local_balance: Vec::new(),
                position,
                local_eval: Evaluation::UNEVALUATED,
                witness: false,
                teams: Vec::new(),
                balance: Vec::new(),
                class,
                seed: ctx.rng.gen(),
                eval: Evaluation::UNEVALUATED,
            });
        }
        self.update_particles(ctx, &mut particles, true);
        self.particles = particles;
    }

    fn step(&mut self, ctx: &mut Ctx<'_>) {
        let n = ctx.problem.len();
        self.update_global(ctx);
        if self.variant == Variant::Paper {
            // The global best's bit mask, shared by every particle.
            self.gb_bits.clear();
            self.gb_bits.resize(n, 0.0);
            if let Some(g) = self.global.first() {
                for &j in g {
                    self.gb_bits[j as usize] = 1.0;
                }
            }
        }
        let mut particles = std::mem::take(&mut self.particles);
        for p in particles.iter_mut() {
            p.seed = ctx.rng.gen();
        }
        self.update_particles(ctx, &mut particles, false);
        self.particles = particles;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::core::generate::generate;
    use crate::core::optimizer::{run, scaled_init, NoObserver, Stop};
    use crate::core::problem::{filter_robots, FeasibilityWeights, Scratch};

    fn problem_for(robots: usize, seed: u64, demand: u32) -> Problem {
        let sc = generate(robots, seed, demand);
        let cand = filter_robots(&sc.robots, sc.task.min_battery);
        Problem::new(&sc.robots, &cand, &sc.task, FeasibilityWeights::default())
    }

    fn scaled(p: &Problem, pop: usize) -> Qmopso {
        Qmopso::new(
            PsoParams::default(),
            Variant::Scaled(ScaledOptions::default()),
            pop,
            scaled_init(p),
            [1.0, 0.0, 0.0],
        )
    }

    #[test]
    fn eq21_fixed_point_is_beta_when_both_bests_are_zero() {
        let q = Qmopso::new(
            PsoParams::default(),
            Variant::Paper,
            10,
            Init::Uniform,
            [1.0, 0.0, 0.0],
        );
        let (a, b) = q.alpha_beta(10_000);
        assert_eq!((a, b), (0.3, 0.7));
        let add = q.additive(a, b);
        let mut v = 0.05;
        for _ in 0..60 {
            v = 0.25 * v + add[0];
        }
        assert!(
            (v - 0.7).abs() < 1e-12,
            "v -> beta, so P(bit = 1) = 1 - beta = alpha"
        );
        // Both bests hold the bit: v -> alpha, P(bit = 1) -> beta.
        let mut v = 0.9;
        for _ in 0..60 {
            v = 0.25 * v + add[3];
        }
        assert!((v - 0.3).abs() < 1e-12);
    }

    #[test]
    fn scaled_alpha_is_tied_to_problem_size() {
        let q = Qmopso::new(
            PsoParams::default(),
            Variant::Scaled(ScaledOptions::default()),
            10,
            Init::Uniform,
            [1.0, 0.0, 0.0],
        );
        let (a, b) = q.alpha_beta(10_000);
        assert!((a - 2.0 / 10_000.0).abs() < 1e-15);
        assert!((a + b - 1.0).abs() < 1e-15);
        assert_eq!(q.alpha_beta(4).0, 0.3, "never above Table I's alpha");
    }

    #[test]
    fn evaluations_are_population_times_iterations_plus_one() {
        let p = problem_for(200, 3, 2);
        for variant in [Variant::Paper, Variant::Scaled(ScaledOptions::default())] {
            let mut q = Qmopso::new(
                PsoParams::default(),
                variant,
                20,
                Init::Uniform,
                [1.0, 0.0, 0.0],
            );
            let r = run(&p, &mut q, Stop::iterations(7), 1, &mut NoObserver);
            assert_eq!(r.evaluations, 20 * 8);
            assert_eq!(r.iterations, 7);
        }
    }

    #[test]
    fn front_is_the_same_whatever_the_number_of_threads() {
        use crate::core::optimizer::run_threads;
        let p = problem_for(800, 3, 4);
        for variant in [Variant::Scaled(ScaledOptions::default()), Variant::Paper] {
            let init = match variant {
                Variant::Paper => Init::Uniform,
                Variant::Scaled(_) => scaled_init(&p),
            };
            let go = |threads| {
                let mut q = Qmopso::new(PsoParams::default(), variant, 25, init, [1.0, 0.0, 0.0]);
                run_threads(
                    &p,
                    &mut q,
                    Stop::iterations(15),
                    4,
                    &mut NoObserver,
                    threads,
                )
            };
            let one = go(1);
            assert!(
                !one.archive.entries().is_empty(),
                "{variant:?}: an empty front proves nothing"
            );
            for threads in [2, 3, 7] {
                let r = go(threads);
                assert_eq!(
                    r.archive.entries(),
                    one.archive.entries(),
                    "{variant:?}, {threads} threads"
                );
                assert_eq!(r.evaluations, one.evaluations);
            }
        }
    }

    /// The AVX2 compilation of the dense pass against the portable body, when
    /// this CPU can run it (the test says on stderr which it compared; without
    /// AVX2 it compares the dispatched pass, which is then the portable body).
    #[test]
    fn dense_pass_is_the_same_on_every_code_path() {
        #[cfg(target_arch = "x86_64")]
        let avx2 = std::arch::is_x86_feature_detected!("avx2");
        #[cfg(not(target_arch = "x86_64"))]
        let avx2 = false;
        let pass = |v: &mut [f32], lb: &[u32], gb: &[f32], idx: &mut Vec<u32>, k, key| {
            #[cfg(target_arch = "x86_64")]
            if avx2 {
                // SAFETY: the CPU supports AVX2, checked above.
                unsafe { dense_pass_avx2(v, lb, gb, idx, k, key) };
                return;
            }
            dense_pass(v, lb, gb, idx, k, key)
        };
        if avx2 {
            eprintln!("dense pass: AVX2 path compared with the portable body");
        } else {
            eprintln!("dense pass: AVX2 path skipped (this CPU has no AVX2); dispatch compared");
        }
        // A length that is not a multiple of the block.
        let n = 3 * DENSE_BLOCK + 37;
        let mut draw = WyRand::new(5);
        let v0: Vec<f32> = (0..n).map(|_| draw.unit() as f32).collect();
        let lb: Vec<u32> = (0..n as u32).filter(|j| j % 3 == 0).collect();
        let gb: Vec<f32> = (0..n).map(|j| (j % 5 == 0) as u8 as f32).collect();
        let k = [0.25, 0.525, -0.1, -0.2];
        let (mut va, mut vb) = (v0.clone(), v0.clone());
        let (mut ia, mut ib) = (vec![9], vec![9]);
        pass(&mut va, &lb, &gb, &mut ia, k, 77);
        dense_pass_body(&mut vb, &lb, &gb, &mut ib, k, 77);
        assert_eq!(va, vb);
        assert_eq!(ia, ib);
        assert_eq!(ia[0], 9, "appended, not overwritten");
        let la = ia.len() - 1;
        // And the members are the bits whose uniform exceeds the new velocity.
        let expect: Vec<u32> = (0..n as u32)
            .filter(|&j| unit_hash(77, j) > va[j as usize])
            .collect();
        assert!(la > 0 && la < n);
        assert_eq!(ia[1..], expect[..]);
    }

    #[test]
    fn same_seed_same_front_other_seed_other_run() {
        let p = problem_for(500, 2, 3);
        let a = run(
            &p,
            &mut scaled(&p, 30),
            Stop::iterations(20),
            9,
            &mut NoObserver,
        );
        let b = run(
            &p,
            &mut scaled(&p, 30),
            Stop::iterations(20),
            9,
            &mut NoObserver,
        );
        assert_eq!(a.archive.entries(), b.archive.entries());
        let c = run(
            &p,
            &mut scaled(&p, 30),
            Stop::iterations(20),
            10,
            &mut NoObserver,
        );
        assert_ne!(a.archive.entries(), c.archive.entries());
    }

    #[test]
    fn front_is_feasible_nondominated_and_trimmed() {
        let p = problem_for(1000, 4, 4);
        let r = run(
            &p,
            &mut scaled(&p, 50),
            Stop::iterations(30),
            1,
            &mut NoObserver,
        );
        assert!(!r.archive.is_empty(), "a 1000-robot D=4 task is coverable");
        let mut sc = Scratch::default();
        for e in r.archive.entries() {
            let ev = p.evaluate(&e.members, &mut sc);
            assert!(ev.feasible);
            assert_eq!(ev.point, e.eval.point);
            assert!(e.members.len() <= p.thresholds.max_robots);
            assert!(
                e.members.windows(2).all(|w| w[0] < w[1]),
                "sorted, no duplicates"
            );
            for f in r.archive.entries() {
                assert!(!crate::core::pareto::dominates(
                    &f.eval.point,
                    &e.eval.point
                ));
            }
        }
        // Trim: the min-robot coalitions have no redundant member.
        let e = r
            .archive
            .entries()
            .iter()
            .min_by(|a, b| a.eval.point[2].total_cmp(&b.eval.point[2]))
            .expect("non-empty");
        for k in 0..e.members.len() {
            let mut m = e.members.clone();
            m.remove(k);
            assert!(!p.evaluate(&m, &mut sc).feasible, "member {k} is redundant");
        }
    }

    /// In coverage `task` the repair's verdict stands in for the evaluation's
    /// feasibility check: every repository entry and every particle evaluates
    /// afresh to what the run recorded, `different` constraints included.
    #[test]
    fn repair_verdict_is_the_evaluation_in_task_coverage() {
        use crate::core::model::{Coverage, LocationalConstraint, Relation};
        let (mut infeasible, mut feasible) = (0, 0);
        for (seed, different) in [(1, false), (2, true), (3, true)] {
            let mut sc = generate(400, seed, 3);
            sc.task.coverage = Coverage::Task;
            if different {
                sc.task.locational_constraints.push(LocationalConstraint {
                    sensor: 1,
                    actuator: 2,
                    relation: Relation::Different,
                });
            }
            // Few members allowed: many repairs fall short.
            sc.task.max_robots = 4;
            let cand = filter_robots(&sc.robots, sc.task.min_battery);
            let p = Problem::new(&sc.robots, &cand, &sc.task, FeasibilityWeights::default());
            let mut q = scaled(&p, 30);
            let r = run(&p, &mut q, Stop::iterations(20), 1, &mut NoObserver);
            let mut scratch = Scratch::default();
            for e in r.archive.entries() {
                assert_eq!(p.evaluate(&e.members, &mut scratch), e.eval, "seed {seed}");
            }
            for particle in &q.particles {
                let fresh = p.evaluate(&particle.position, &mut scratch);
                assert_eq!(fresh, particle.eval, "seed {seed}");
                infeasible += usize::from(!fresh.feasible);
                feasible += usize::from(fresh.feasible);
            }
        }
        assert!(infeasible > 0 && feasible > 0, "{infeasible} / {feasible}");
    }

    #[test]
    fn paper_profile_at_scale_keeps_about_half_the_bits() {
        // The documented failure mode of uniform init with Table I: a bit neither
        // best holds is 1 with probability alpha = 0.3, one both hold with 0.7,
        // one only the local (global) best holds with 1 - 0.567 (1 - 0.433). With
        // bests that are themselves positions of share s, the next share is
        // 0.3 (1-s)^2 + s (1-s) + 0.7 s^2 = 0.3 + 0.4 s: the swarm stays at its
        // fixed point s = 0.5 (about half the candidates), far above max_robots.
        let p = problem_for(2000, 1, 20);
        let mut q = Qmopso::new(
            PsoParams::default(),
            Variant::Paper,
            10,
            Init::Uniform,
            [1.0, 0.0, 0.0],
        );
        let r = run(&p, &mut q, Stop::iterations(10), 1, &mut NoObserver);
        let sizes: Vec<usize> = q.particles.iter().map(|x| x.position.len()).collect();
        let mean = sizes.iter().sum::<usize>() as f64 / sizes.len() as f64 / p.len() as f64;
        // 10 particles of about 2000 bits each: one particle's share has a spread
        // of about 0.011, so these bands fail only when the dynamics change (an
        // all-ones or an empty particle, or the share drifting to alpha, lands
        // far outside).
        assert!((mean - 0.5).abs() < 0.04, "mean share {mean}");
        for (k, &n) in sizes.iter().enumerate() {
            let share = n as f64 / p.len() as f64;
            assert!(
                (share - 0.5).abs() < 0.08,
                "particle {k} holds a share {share}"
            );
        }
        // So every coalition found is far above max_robots (and some are found).
        let entries = r.archive.entries();
        assert!(!entries.is_empty(), "nothing in the archive");
        assert!(entries
            .iter()
            .all(|e| e.members.len() > p.thresholds.max_robots));
    }
}
