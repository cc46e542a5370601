//! The coalition problem over the filtered candidates: objectives, the feasibility
//! degree (paper eqs. 24-27) and constraint domination. The repository
//! ([`super::archive`]) and the evaluator with its timings ([`super::evaluator`])
//! have modules of their own, re-exported here.
//!
//! A coalition is handed around as a sorted list of candidate indices (`&[u32]`): at
//! thousands of candidates and coalitions of a few dozen members this is what keeps
//! one evaluation at about a microsecond, whatever the optimizer's own representation.
pub use super::archive::{Archive, Entry};
pub use super::evaluator::{Evaluator, Timings};
use super::model::{Coverage, Relation, Robot, Task};
use super::pareto::{dominates, Point};
use super::teams::{TeamScratch, TeamStats, Teams, SEARCH_BUDGET};

/// Tolerance of "the coalition's sum is >= the requirement".
pub const CAP_TOL: f64 = 1e-9;

/// Weights of the feasibility degree `P_feas = W_T sat_T + W_C sat_C` (eq. 26).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FeasibilityWeights {
    /// `W_T`, weight of the capability requirements.
    pub w_t: f64,
    /// `W_C`, weight of the locational constraints.
    pub w_c: f64,
}

impl Default for FeasibilityWeights {
    fn default() -> Self {
        FeasibilityWeights { w_t: 0.5, w_c: 0.5 }
    }
}

/// The selection thresholds of Algorithm 1.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Thresholds {
    /// Most members.
    pub max_robots: usize,
    /// Latest arrival, seconds.
    pub max_time: f64,
    /// Highest total cost.
    pub max_cost: f64,
}

impl Thresholds {
    /// Which threshold `p` breaks, if any (`"max_time"`, `"max_cost"`, `"max_robots"`).
    pub fn violated(&self, p: &Point) -> Option<&'static str> {
        if p[0] > self.max_time {
            Some("max_time")
        } else if p[1] > self.max_cost {
            Some("max_cost")
        } else if p[2] > self.max_robots as f64 {
            Some("max_robots")
        } else {
            None
        }
    }
}

/// Result of evaluating one coalition.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Evaluation {
    /// `[time, cost, robot_count]`.
    pub point: Point,
    /// Share of positive capability components met (eq. 24).
    pub sat_t: f64,
    /// Share of locational constraints met (eq. 25).
    pub sat_c: f64,
    /// Feasibility degree (eq. 26); 1 for a feasible coalition.
    pub p_feas: f64,
    /// `sat_T = 1` and `sat_C = 1` and not empty.
    pub feasible: bool,
}

/// Outcome of comparing two coalitions under constraint domination.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Cmp {
    /// The first is better.
    First,
    /// The second is better.
    Second,
    /// Neither is better.
    Neither,
}

/// Constraint domination (spec "Comparing two coalitions"): both feasible, Pareto
/// dominance; one feasible, it wins; both infeasible, the higher `P_feas` wins.
pub fn compare(a: &Evaluation, b: &Evaluation) -> Cmp {
    match (a.feasible, b.feasible) {
        (true, true) => {
            if dominates(&a.point, &b.point) {
                Cmp::First
            } else if dominates(&b.point, &a.point) {
                Cmp::Second
            } else {
                Cmp::Neither
            }
        }
        (true, false) => Cmp::First,
        (false, true) => Cmp::Second,
        (false, false) => {
            if a.p_feas > b.p_feas + 1e-12 {
                Cmp::First
            } else if b.p_feas > a.p_feas + 1e-12 {
                Cmp::Second
            } else {
                Cmp::Neither
            }
        }
    }
}

#[derive(Debug, Clone, Copy)]
struct Constraint {
    /// Dimension index of the sensing kind.
    s: usize,
    /// Dimension index of the actuating kind (r + l).
    a: usize,
    relation: Relation,
    /// For `same`: the extended column of the carriers' sensing sum (the actuating
    /// sum is the next column).
    col: usize,
}

/// Indices of the robots that pass the filtering rule (Algorithm 1, `Filter_Robots`):
/// `battery >= min_battery`. The caller hands in only robots that are idle and known.
pub fn filter_robots(robots: &[Robot], min_battery: f64) -> Vec<usize> {
    robots
        .iter()
        .enumerate()
        .filter(|(_, r)| r.battery >= min_battery)
        .map(|(i, _)| i)
        .collect()
}

/// The problem over a set of candidates. Data are kept flat (structure of arrays)
/// for cache-friendly evaluation.
#[derive(Debug, Clone)]
pub struct Problem {
    ids: Vec<String>,
    source: Vec<usize>,
    dims: usize,
    /// Extended rows, `ew` wide: the capabilities (sensing then actuating), then for
    /// every `same` constraint the carrier's sensing and actuating amounts (0 for a
    /// non-carrier). One pass over a coalition's rows gives every sum the capability
    /// requirements and the `same` constraints need.
    ext: Vec<f64>,
    /// The same matrix as bit planes when every value is a small non-negative
    /// integer (see [`Planes`]); built at the first dense coalition's sums.
    planes: std::sync::OnceLock<Option<Planes>>,
    ew: usize,
    /// Requirement of every extended column.
    ext_req: Vec<f64>,
    /// Extended columns with a positive requirement.
    ext_positive: Vec<usize>,
    time: Vec<f64>,
    cost: Vec<f64>,
    req: Vec<f64>,
    positive: Vec<usize>,
    constraints: Vec<Constraint>,
    weights: FeasibilityWeights,
    coverage: Coverage,
    /// The sub-task teams in coverage `subtasks` with two or more sub-tasks.
    teams: Option<Teams>,
    /// Node budget of the teams' exact search in evaluations (see [`super::teams`]).
    search_budget: u64,
    /// The task's thresholds (used for selection, and by steering optimizers).
    pub thresholds: Thresholds,
}

/// The extended matrix as bit planes, for capabilities that are small
/// non-negative integers (the generator's, and typical hand-made fleets): plane
/// `b` of column `c` has bit `i` set when bit `b` of candidate `i`'s value is 1.
/// A dense coalition's column sums are then `sum_b 2^b popcount(mask & plane)`,
/// about `ew * bits * n / 64` word operations instead of `ew` additions per
/// member (thousands of members in the paper profile). Exact: integer sums below
/// 2^53 are what the row-by-row f64 additions give, to the bit.
#[derive(Debug, Clone)]
struct Planes {
    /// 64-bit words per plane.
    words: usize,
    /// Per column, its planes' `(start word, bits)`.
    cols: Vec<(usize, u32)>,
    data: Vec<u64>,
    /// Coalitions of at least this many members use the planes.
    dense_from: usize,
}

impl Planes {
    /// Largest value (exclusive) the planes represent.
    const LIMIT: f64 = 256.0;

    /// The planes of `ext` (`n` rows of `ew`), or `None` when some value is not an
    /// integer in `0..LIMIT`.
    fn new(ext: &[f64], ew: usize, n: usize) -> Option<Planes> {
        if n == 0
            || !ext
                .iter()
                .all(|&v| (0.0..Self::LIMIT).contains(&v) && v.fract() == 0.0)
        {
            return None;
        }
        let words = n.div_ceil(64);
        let mut cols = Vec::with_capacity(ew);
        let mut data = Vec::new();
        for c in 0..ew {
            let max = (0..n).map(|i| ext[i * ew + c] as u64).max().unwrap_or(0);
            let bits = 64 - max.leading_zeros();
            cols.push((data.len(), bits));
            for b in 0..bits {
                let start = data.len();
                data.resize(start + words, 0);
                for i in 0..n {
                    if (ext[i * ew + c] as u64 >> b) & 1 == 1 {
                        data[start + i / 64] |= 1 << (i % 64);
                    }
                }
            }
        }
        let planes: usize = cols.iter().map(|&(_, b)| b as usize).sum();
        // Row by row costs about ew per member; the planes about `planes * words`
        // for any coalition, plus one step per member for its mask.
        let dense_from = (planes * words / ew.max(1)).max(64);
        Some(Planes {
            words,
            cols,
            data,
            dense_from,
        })
    }

    /// Adds the column sums of `members` to `sums`.
    fn add(&self, members: &[u32], sums: &mut [f64]) {
        let mut mask = vec![0u64; self.words];
        for &m in members {
            if let Some(w) = mask.get_mut(m as usize / 64) {
                *w |= 1 << (m % 64);
            }
        }
        #[inline(always)]
        fn count(p: &Planes, mask: &[u64], sums: &mut [f64]) {
            for (s, &(start, bits)) in sums.iter_mut().zip(&p.cols) {
                let mut total = 0u64;
                for b in 0..bits as usize {
                    let plane = &p.data[start + b * p.words..start + (b + 1) * p.words];
                    let ones: u64 = plane
                        .iter()
                        .zip(mask)
                        .map(|(x, y)| u64::from((x & y).count_ones()))
                        .sum();
                    total += ones << b;
                }
                *s += total as f64;
            }
        }
        #[cfg(target_arch = "x86_64")]
        #[target_feature(enable = "popcnt")]
        fn count_popcnt(p: &Planes, mask: &[u64], sums: &mut [f64]) {
            count(p, mask, sums)
        }
        #[cfg(target_arch = "x86_64")]
        {
            if std::arch::is_x86_feature_detected!("popcnt") {
                // SAFETY: the CPU has POPCNT, checked just above.
                unsafe { count_popcnt(self, &mask, sums) };
                return;
            }
        }
        count(self, &mask, sums)
    }
}

impl Problem {
    /// Builds the problem for `task` over `robots[i]` for `i` in `candidates`. The task
    /// must be valid for the robots' vector lengths (see [`Task::validate`]).
    pub fn new(
        robots: &[Robot],
        candidates: &[usize],
        task: &Task,
        weights: FeasibilityWeights,
    ) -> Problem {
        let (s_req, a_req) = task.requirement();
        let r = s_req.len();
        let dims = r + a_req.len();
        let mut req = s_req;
        req.extend_from_slice(&a_req);
        let positive = (0..dims).filter(|&k| req[k] > 0.0).collect();
        let n = candidates.len();
        let mut constraints: Vec<Constraint> =
            Vec::with_capacity(task.locational_constraints.len());
        let mut ew = dims;
        for c in &task.locational_constraints {
            let col = if c.relation == Relation::Same {
                ew += 2;
                ew - 2
            } else {
                usize::MAX
            };
            constraints.push(Constraint {
                s: c.sensor,
                a: r + c.actuator,
                relation: c.relation,
                col,
            });
        }
        let mut ext_req = req.clone();
        for c in constraints.iter().filter(|c| c.relation == Relation::Same) {
            ext_req.push(req[c.s]);
            ext_req.push(req[c.a]);
        }
        let ext_positive = (0..ew).filter(|&k| ext_req[k] > 0.0).collect();
        let same_cols: Vec<usize> = constraints
            .iter()
            .filter(|c| c.relation == Relation::Same)
            .map(|c| c.col)
            .collect();
        let teams = match task.coverage {
            Coverage::Subtasks => Teams::new(task, ew, dims, &same_cols),
            Coverage::Task => None,
        };
        let mut ext = Vec::with_capacity(n * ew);
        let mut time = Vec::with_capacity(n);
        let mut cost = Vec::with_capacity(n);
        let mut ids = Vec::with_capacity(n);
        for &i in candidates {
            let rb = &robots[i];
            let row_start = ext.len();
            for k in 0..dims {
                let v = if k < r {
                    rb.sensing.get(k)
                } else {
                    rb.actuating.get(k - r)
                };
                ext.push(v.copied().unwrap_or(0.0));
            }
            for c in constraints.iter().filter(|c| c.relation == Relation::Same) {
                let (vs, va) = (ext[row_start + c.s], ext[row_start + c.a]);
                let carrier = vs > 0.0 && va > 0.0;
                ext.push(if carrier { vs } else { 0.0 });
                ext.push(if carrier { va } else { 0.0 });
            }
            time.push(rb.travel_time(task.target));
            cost.push(rb.cost);
            ids.push(rb.id.clone());
        }
        Problem {
            planes: std::sync::OnceLock::new(),
            ids,
            source: candidates.to_vec(),
            dims,
            ext,
            ew,
            ext_req,
            ext_positive,
            time,
            cost,
            req,
            positive,
            constraints,
            weights,
            coverage: task.coverage,
            teams,
            search_budget: SEARCH_BUDGET,
            thresholds: Thresholds {
                max_robots: task.max_robots,
                max_time: task.max_time,
                max_cost: task.max_cost,
            },
        }
    }

    /// Number of candidates (the particle dimension).
    pub fn len(&self) -> usize {
        self.ids.len()
    }

    /// True when there are no candidates.
    pub fn is_empty(&self) -> bool {
        self.ids.is_empty()
    }

    /// Number of capability dimensions (r + d).
    pub fn dims(&self) -> usize {
        self.dims
    }

    /// Id of candidate `i`.
    pub fn id(&self, i: usize) -> &str {
        &self.ids[i]
    }

    /// Index in the robots slice the problem was built from.
    pub fn source_index(&self, i: usize) -> usize {
        self.source[i]
    }

    /// Capability vector (sensing then actuating) of candidate `i`.
    pub fn caps(&self, i: usize) -> &[f64] {
        &self.ext[i * self.ew..i * self.ew + self.dims]
    }

    /// Width of an extended row (see [`Problem::ext_row`]).
    pub fn ext_width(&self) -> usize {
        self.ew
    }

    /// Extended row of candidate `i`: capabilities, then per `same` constraint the
    /// carrier's two amounts (0 when it does not carry both).
    pub fn ext_row(&self, i: usize) -> &[f64] {
        &self.ext[i * self.ew..(i + 1) * self.ew]
    }

    /// Requirement of every extended column.
    pub fn ext_requirement(&self) -> &[f64] {
        &self.ext_req
    }

    /// Extended columns with a positive requirement.
    pub fn ext_positive(&self) -> &[usize] {
        &self.ext_positive
    }

    /// The task's coverage mode.
    pub fn coverage(&self) -> Coverage {
        self.coverage
    }

    /// Number of sub-task teams feasibility assigns members to: the sub-task count
    /// in coverage `subtasks` (when it is two or more), else 1.
    pub fn teams(&self) -> usize {
        self.teams.as_ref().map_or(1, |t| t.len())
    }

    /// Requirement of team `k` over the extended columns (see [`Problem::ext_row`]):
    /// sub-task `k`'s capabilities, then per `same` constraint `S_k[j]`, `A_k[l]`.
    /// With a single team, the task's requirement.
    pub fn team_requirement(&self, k: usize) -> &[f64] {
        match &self.teams {
            Some(t) => t.requirement(k),
            None => &self.ext_req,
        }
    }

    /// Team `t`'s sub-task as a problem of its own in coverage `task`: the same
    /// candidates, rows and thresholds, team `t`'s requirement (its capabilities
    /// and its `same` constraints' columns). A coalition feasible here is a
    /// staffing of that team alone; the sum over the teams of such a problem's
    /// optimum bounds the whole problem's (the teams are disjoint). `None` when
    /// there are no teams.
    pub fn team_alone(&self, t: usize) -> Option<Problem> {
        let teams = self.teams.as_ref()?;
        let ext_req = teams.requirement(t).to_vec();
        let req = ext_req[..self.dims].to_vec();
        Some(Problem {
            planes: std::sync::OnceLock::new(),
            ext_positive: (0..self.ew).filter(|&k| ext_req[k] > 0.0).collect(),
            positive: (0..self.dims).filter(|&k| req[k] > 0.0).collect(),
            ext_req,
            req,
            coverage: Coverage::Task,
            teams: None,
            ..self.clone()
        })
    }

    /// The teams of coverage `subtasks`, when there are several.
    pub fn team_rules(&self) -> Option<&Teams> {
        self.teams.as_ref()
    }

    /// A feasible team for every member (in `members` order, sorted candidate
    /// indices), decided exactly; `None` when the coalition is infeasible. With a
    /// single team (coverage `task`, or one sub-task) every member is in team 0.
    pub fn assign(&self, members: &[u32], scratch: &mut Scratch) -> Option<Vec<u16>> {
        self.assign_within(members, scratch, SEARCH_BUDGET)
    }

    /// [`Problem::assign`] with the teams' exact search limited to `budget`
    /// nodes: `None` when the coalition is infeasible or the search could not
    /// decide it. The search is deterministic, so the teams found within a
    /// smaller budget are those a larger one finds.
    pub fn assign_within(
        &self,
        members: &[u32],
        scratch: &mut Scratch,
        budget: u64,
    ) -> Option<Vec<u16>> {
        let (sat_t, sat_c) = self.satisfaction_within(members, scratch, budget);
        if members.is_empty() || sat_t < 1.0 || sat_c < 1.0 {
            return None;
        }
        Some(match &self.teams {
            Some(_) => scratch.teams.assignment.clone(),
            None => vec![0; members.len()],
        })
    }

    /// The teams of a feasible coalition: `known` (one team per member, e.g. an
    /// optimizer's witness) when it checks out, else [`Problem::assign`]'s.
    pub fn teams_of(
        &self,
        members: &[u32],
        known: &[u16],
        scratch: &mut Scratch,
    ) -> Option<Vec<u16>> {
        if let Some(t) = &self.teams {
            if !known.is_empty() && t.verify(self, members, known, &mut scratch.teams) {
                return Some(known.to_vec());
            }
        }
        self.assign(members, scratch)
    }

    /// Sets the node budget of the teams' exact search in [`Problem::evaluate`],
    /// [`Problem::satisfaction`] and [`Problem::feasible_from_sums`] (default
    /// [`SEARCH_BUDGET`]; [`Problem::assign`] always uses that). A coalition the
    /// search cannot decide within the budget counts as infeasible.
    pub fn set_search_budget(&mut self, nodes: u64) {
        self.search_budget = nodes;
    }

    /// True when a member's removal can break feasibility even though every
    /// extended sum still covers its requirement (`different` constraints, or
    /// sub-task teams): checks after such a removal need the members.
    pub fn needs_member_check(&self) -> bool {
        self.has_different() || self.teams.is_some()
    }

    /// True when the problem has `different` constraints (which extended sums
    /// alone cannot decide).
    pub fn has_different(&self) -> bool {
        self.constraints
            .iter()
            .any(|c| c.relation == Relation::Different)
    }

    /// Adds the extended rows of `members` into `sums` (length `ext_width`). The
    /// common widths get a fixed-size loop the compiler unrolls and vectorizes
    /// (a coalition of the paper profile at 10,000 robots has thousands of members).
    pub fn add_rows(&self, members: &[u32], sums: &mut [f64]) {
        // The planes pay from about `n / 64` members per bit of the largest value
        // on (see `Planes::new`): smaller coalitions never build them.
        if members.len() >= (self.len() / 32).max(64) {
            let planes = self
                .planes
                .get_or_init(|| Planes::new(&self.ext, self.ew, self.len()));
            if let Some(planes) = planes {
                if members.len() >= planes.dense_from {
                    planes.add(members, sums);
                    return;
                }
            }
        }
        self.add_rows_gather(members, sums);
    }

    /// [`Problem::add_rows`] row by row.
    fn add_rows_gather(&self, members: &[u32], sums: &mut [f64]) {
        #[inline(always)]
        fn fixed<const W: usize>(ext: &[f64], members: &[u32], sums: &mut [f64]) {
            let mut acc = [0.0f64; W];
            for &m in members {
                let start = m as usize * W;
                if let Some(row) = ext.get(start..start + W) {
                    for c in 0..W {
                        acc[c] += row[c];
                    }
                }
            }
            for (s, a) in sums.iter_mut().zip(acc) {
                *s += a;
            }
        }
        #[inline(always)]
        fn any(ext: &[f64], ew: usize, members: &[u32], sums: &mut [f64]) {
            match ew {
                6 => fixed::<6>(ext, members, sums),
                8 => fixed::<8>(ext, members, sums),
                10 => fixed::<10>(ext, members, sums),
                12 => fixed::<12>(ext, members, sums),
                16 => fixed::<16>(ext, members, sums),
                ew => {
                    for &m in members {
                        let row = &ext[m as usize * ew..(m as usize + 1) * ew];
                        for (s, v) in sums.iter_mut().zip(row) {
                            *s += v;
                        }
                    }
                }
            }
        }
        // The same code compiled for AVX2 where the CPU has it: each column is
        // still summed member after member (no reassociation, no fused
        // multiply-add), so the sums are identical on every CPU.
        #[cfg(target_arch = "x86_64")]
        #[target_feature(enable = "avx2")]
        fn any_avx2(ext: &[f64], ew: usize, members: &[u32], sums: &mut [f64]) {
            any(ext, ew, members, sums)
        }
        #[cfg(target_arch = "x86_64")]
        {
            if members.len() >= 64 && std::arch::is_x86_feature_detected!("avx2") {
                // SAFETY: the CPU supports AVX2, checked just above.
                unsafe { any_avx2(&self.ext, self.ew, members, sums) };
                return;
            }
        }
        any(&self.ext, self.ew, members, sums)
    }

    /// Feasibility from extended sums (as [`Problem::ext_row`] rows add up) and,
    /// for `different` constraints, the members.
    pub fn feasible_from_sums(&self, sums: &[f64], members: &[u32], scratch: &mut Scratch) -> bool {
        if members.is_empty() {
            return false;
        }
        if !self
            .ext_positive
            .iter()
            .all(|&k| sums[k] >= self.ext_req[k] - CAP_TOL)
        {
            return false;
        }
        if let Some(teams) = &self.teams {
            return teams
                .check(self, members, sums, &mut scratch.teams, self.search_budget)
                .feasible;
        }
        self.constraints
            .iter()
            .filter(|c| c.relation == Relation::Different)
            .all(|c| self.constraint_met(c, members, sums, scratch))
    }

    /// Arrival time of candidate `i` (distance to the target / speed).
    pub fn time_of(&self, i: usize) -> f64 {
        self.time[i]
    }

    /// Candidate indices ordered by arrival time, fastest first (ties by index).
    pub fn by_arrival(&self) -> Vec<usize> {
        let mut order: Vec<usize> = (0..self.len()).collect();
        order.sort_by(|&a, &b| self.time[a].total_cmp(&self.time[b]).then(a.cmp(&b)));
        order
    }

    /// Deployment cost of candidate `i`.
    pub fn cost_of(&self, i: usize) -> f64 {
        self.cost[i]
    }

    /// The task requirement (sensing then actuating).
    pub fn requirement(&self) -> &[f64] {
        &self.req
    }

    /// Dimension indices with a positive requirement.
    pub fn positive_components(&self) -> &[usize] {
        &self.positive
    }

    /// Locational constraints as `(sensing dim, actuating dim, relation)`.
    pub fn constraints(&self) -> impl Iterator<Item = (usize, usize, Relation)> + '_ {
        self.constraints.iter().map(|c| (c.s, c.a, c.relation))
    }

    /// The objective vector of a coalition (no feasibility check).
    pub fn objectives(&self, members: &[u32]) -> Point {
        // Times are finite and non-negative (validated), so a plain comparison
        // gives `f64::max` without its NaN handling.
        let mut t = 0.0f64;
        let mut c = 0.0;
        for &m in members {
            let m = m as usize;
            let tm = self.time.get(m).copied().unwrap_or(0.0);
            t = if tm > t { tm } else { t };
            c += self.cost.get(m).copied().unwrap_or(0.0);
        }
        [t, c, members.len() as f64]
    }

    /// Evaluates a coalition: objectives and feasibility degree.
    pub fn evaluate(&self, members: &[u32], scratch: &mut Scratch) -> Evaluation {
        self.evaluate_with_point(self.objectives(members), members, scratch)
    }

    /// [`Problem::evaluate`] given the coalition's objective vector `point`
    /// (as [`Problem::objectives`] computes it).
    pub fn evaluate_with_point(
        &self,
        point: Point,
        members: &[u32],
        scratch: &mut Scratch,
    ) -> Evaluation {
        let (sat_t, sat_c) = self.satisfaction(members, scratch);
        self.finish(point, sat_t, sat_c, members.is_empty())
    }

    /// `P_feas` and the feasible flag from the two satisfaction degrees.
    pub(super) fn finish(&self, point: Point, sat_t: f64, sat_c: f64, empty: bool) -> Evaluation {
        let feasible = !empty && sat_t >= 1.0 && sat_c >= 1.0;
        let p_feas = if feasible {
            1.0
        } else {
            self.weights.w_t * sat_t + self.weights.w_c * sat_c
        };
        Evaluation {
            point,
            sat_t,
            sat_c,
            p_feas,
            feasible,
        }
    }

    /// `(sat_T, sat_C)` of a coalition (eqs. 24-25), exact for both relations.
    pub fn satisfaction(&self, members: &[u32], scratch: &mut Scratch) -> (f64, f64) {
        self.satisfaction_within(members, scratch, self.search_budget)
    }

    /// [`Problem::satisfaction`] with the teams' search budget `budget`.
    fn satisfaction_within(
        &self,
        members: &[u32],
        scratch: &mut Scratch,
        budget: u64,
    ) -> (f64, f64) {
        let ew = self.ew;
        let mut sums = std::mem::take(&mut scratch.sums);
        sums.clear();
        sums.resize(ew, 0.0);
        self.add_rows(members, &mut sums);
        if let Some(teams) = &self.teams {
            let check = teams.check(self, members, &sums, &mut scratch.teams, budget);
            scratch.sums = sums;
            return (check.sat_t, check.sat_c);
        }
        let sat_t = if self.positive.is_empty() {
            1.0
        } else {
            let met = self
                .positive
                .iter()
                .filter(|&&k| sums[k] >= self.req[k] - CAP_TOL)
                .count();
            met as f64 / self.positive.len() as f64
        };
        let sat_c = if self.constraints.is_empty() {
            1.0
        } else {
            let met = self
                .constraints
                .iter()
                .filter(|c| self.constraint_met(c, members, &sums, scratch))
                .count();
            met as f64 / self.constraints.len() as f64
        };
        scratch.sums = sums;
        (sat_t, sat_c)
    }

    fn constraint_met(
        &self,
        c: &Constraint,
        members: &[u32],
        sums: &[f64],
        scratch: &mut Scratch,
    ) -> bool {
        let (rs, ra) = (self.req[c.s], self.req[c.a]);
        match c.relation {
            Relation::Same => sums[c.col] >= rs - CAP_TOL && sums[c.col + 1] >= ra - CAP_TOL,
            Relation::Different => {
                let ew = self.ew;
                let (mut s_only, mut a_only) = (0.0, 0.0);
                scratch.both.clear();
                for &m in members {
                    let row = &self.ext[m as usize * ew..(m as usize + 1) * ew];
                    match (row[c.s] > 0.0, row[c.a] > 0.0) {
                        (true, true) => scratch.both.push((row[c.s], row[c.a])),
                        (true, false) => s_only += row[c.s],
                        (false, true) => a_only += row[c.a],
                        (false, false) => {}
                    }
                }
                can_split(rs - s_only, ra - a_only, &mut scratch.both)
            }
        }
    }
}

/// Whether the members carrying both kinds, `both[i] = (s_i, a_i)`, can be split into
/// a group supplying at least `need_s` of the sensing kind and a disjoint group
/// supplying at least `need_a` of the actuating kind. Decided exactly.
///
/// Putting a set `X` on the sensing side works iff `sum_X s >= need_s` and
/// `sum_X a <= total_a - need_a`: a 0/1 knapsack (value `s`, weight `a`, capacity
/// `total_a - need_a`) whose optimum must reach `need_s`. Integer weights (the usual
/// case: counts of sensors and actuators) are solved by dynamic programming over the
/// capacity; real weights by branch and bound with the fractional (Dantzig) bound.
/// Both are exact; cheap checks (the greedy solution, the fractional bound) settle
/// most cases first.
pub fn can_split(need_s: f64, need_a: f64, both: &mut [(f64, f64)]) -> bool {
    let need_s = need_s - CAP_TOL;
    let need_a = need_a - CAP_TOL;
    let total_s: f64 = both.iter().map(|b| b.0).sum();
    let total_a: f64 = both.iter().map(|b| b.1).sum();
    if need_s <= 0.0 && need_a <= 0.0 {
        return true;
    }
    if need_s > total_s || need_a > total_a {
        return false;
    }
    if need_s <= 0.0 || need_a <= 0.0 {
        // Everything goes to the side that still needs it.
        return true;
    }
    let cap = total_a - need_a;
    // Sort by value density s/a, best first (a > 0 for every entry).
    both.sort_by(|x, y| (y.0 * x.1).total_cmp(&(x.0 * y.1)));
    // Greedy (a lower bound) and fractional bound (an upper bound).
    let (mut w, mut v, mut frac) = (0.0, 0.0, 0.0);
    let mut greedy = 0.0;
    let mut filled = false;
    for &(s, a) in both.iter() {
        if !filled {
            if w + a <= cap + 1e-12 {
                w += a;
                v += s;
            } else {
                frac = v + s * (cap - w) / a;
                filled = true;
            }
        }
    }
    if !filled {
        frac = v;
    }
    // Greedy with skipping: keep adding any item that still fits.
    let mut gw = 0.0;
    for &(s, a) in both.iter() {
        if gw + a <= cap + 1e-12 {
            gw += a;
            greedy += s;
        }
    }
    if greedy >= need_s {
        return true;
    }
    if frac < need_s {
        return false;
    }
    let integral = both.iter().all(|b| b.1.fract() == 0.0) && cap < 1e5;
    if integral {
        // best[w] = most sensing reachable with actuating weight exactly <= w.
        let c = cap.floor() as usize;
        let mut best = vec![0.0f64; c + 1];
        for &(s, a) in both.iter() {
            let a = a as usize;
            if a > c {
                continue;
            }
            for w in (a..=c).rev() {
                let cand = best[w - a] + s;
                if cand > best[w] {
                    best[w] = cand;
                }
            }
        }
        return best[c] >= need_s;
    }
    branch_and_bound(both, 0, cap, 0.0, need_s)
}

fn branch_and_bound(items: &[(f64, f64)], k: usize, cap: f64, value: f64, need: f64) -> bool {
    if value >= need {
        return true;
    }
    if k == items.len() {
        return false;
    }
    // Fractional bound over items[k..] (sorted by density).
    let (mut w, mut v) = (0.0, value);
    for &(s, a) in &items[k..] {
        if w + a <= cap + 1e-12 {
            w += a;
            v += s;
        } else {
            v += s * (cap - w) / a;
            break;
        }
    }
    if v < need {
        return false;
    }
    let (s, a) = items[k];
    (a <= cap + 1e-12 && branch_and_bound(items, k + 1, cap - a, value + s, need))
        || branch_and_bound(items, k + 1, cap, value, need)
}

/// Reusable buffers for [`Problem::evaluate`].
#[derive(Debug, Default, Clone)]
pub struct Scratch {
    sums: Vec<f64>,
    both: Vec<(f64, f64)>,
    teams: TeamScratch,
}

impl Scratch {
    /// How the sub-task team checks made with this scratch were decided.
    pub fn team_stats(&self) -> TeamStats {
        self.teams.stats
    }

    /// The sub-task team check's buffers.
    pub fn teams_mut(&mut self) -> &mut TeamScratch {
        &mut self.teams
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::core::model::{CriteriaWeights, LocationalConstraint, SubTask};

    pub(crate) fn robot(
        id: &str,
        s: [f64; 2],
        a: [f64; 2],
        pos: [f64; 3],
        speed: f64,
        cost: f64,
    ) -> Robot {
        Robot {
            id: id.into(),
            sensing: s.to_vec(),
            actuating: a.to_vec(),
            battery: 1.0,
            speed,
            cost,
            position: pos,
        }
    }

    fn task(s: [f64; 2], a: [f64; 2], lc: Vec<LocationalConstraint>) -> Task {
        Task {
            id: "t".into(),
            target: [0.0, 0.0, 0.0],
            subtasks: vec![SubTask {
                name: "x".into(),
                sensing: s.to_vec(),
                actuating: a.to_vec(),
            }],
            locational_constraints: lc,
            max_robots: 10,
            max_time: 1e9,
            max_cost: 1e9,
            min_battery: 0.0,
            criteria_weights: CriteriaWeights::default(),
            coverage: crate::core::model::Coverage::Task,
        }
    }

    fn problem(robots: &[Robot], t: &Task) -> Problem {
        let idx: Vec<usize> = (0..robots.len()).collect();
        Problem::new(robots, &idx, t, FeasibilityWeights::default())
    }

    #[test]
    fn bit_planes_give_the_row_by_row_sums() {
        use crate::core::generate::generate;
        use rand::{Rng, SeedableRng};
        let sc = generate(700, 3, 4);
        let idx: Vec<usize> = (0..sc.robots.len()).collect();
        let p = Problem::new(&sc.robots, &idx, &sc.task, FeasibilityWeights::default());
        let planes = Planes::new(&p.ext, p.ew, p.len());
        let planes = planes
            .as_ref()
            .expect("the generator's capabilities are small integers");
        let mut rng = rand_pcg::Pcg64::seed_from_u64(1);
        for density in [0.02, 0.3, 0.9, 1.0] {
            let members: Vec<u32> = (0..p.len() as u32)
                .filter(|_| rng.gen::<f64>() < density)
                .collect();
            let (mut a, mut b) = (vec![0.5; p.ext_width()], vec![0.5; p.ext_width()]);
            planes.add(&members, &mut a);
            p.add_rows_gather(&members, &mut b);
            assert_eq!(a, b, "density {density}");
            assert!(a.iter().any(|&x| x > 0.5));
        }
        // Not integers: no planes, and add_rows still sums row by row.
        let mut robots = sc.robots.clone();
        robots[5].sensing[0] = 0.25;
        let q = Problem::new(&robots, &idx, &sc.task, FeasibilityWeights::default());
        assert!(Planes::new(&q.ext, q.ew, q.len()).is_none());
        let all: Vec<u32> = (0..q.len() as u32).collect();
        let mut s = vec![0.0; q.ext_width()];
        q.add_rows(&all, &mut s);
        let direct: f64 = robots.iter().map(|r| r.sensing[0]).sum();
        assert_eq!(s[0], direct);
    }

    #[test]
    fn objectives_by_hand() {
        // r0: 30 m at 1.5 m/s = 20 s; r1: 50 m (3-4-5 scaled) at 2 m/s = 25 s.
        let robots = vec![
            robot("r0", [1.0, 0.0], [0.0, 0.0], [30.0, 0.0, 0.0], 1.5, 4.0),
            robot("r1", [0.0, 1.0], [0.0, 0.0], [30.0, 40.0, 0.0], 2.0, 2.5),
        ];
        let p = problem(&robots, &task([1.0, 1.0], [0.0, 0.0], vec![]));
        let pt = p.objectives(&[0, 1]);
        assert!((pt[0] - 25.0).abs() < 1e-12);
        assert!((pt[1] - 6.5).abs() < 1e-12);
        assert_eq!(pt[2], 2.0);
        assert!((p.objectives(&[0])[0] - 20.0).abs() < 1e-12);
    }

    #[test]
    fn sat_t_counts_positive_components() {
        let robots = vec![
            robot("r0", [2.0, 0.0], [1.0, 0.0], [0.0; 3], 1.0, 1.0),
            robot("r1", [0.0, 1.0], [0.0, 0.0], [0.0; 3], 1.0, 1.0),
        ];
        // Requirement S = [2, 2], A = [1, 0]: U = 3.
        let p = problem(&robots, &task([2.0, 2.0], [1.0, 0.0], vec![]));
        let mut sc = Scratch::default();
        let e = p.evaluate(&[0], &mut sc);
        assert!((e.sat_t - 2.0 / 3.0).abs() < 1e-12);
        let e = p.evaluate(&[0, 1], &mut sc);
        assert!((e.sat_t - 2.0 / 3.0).abs() < 1e-12, "s2 = 1 < 2");
        assert!(!e.feasible);
        // P_feas = 0.5 * 2/3 + 0.5 * 1 (no constraints).
        assert!((e.p_feas - (0.5 * 2.0 / 3.0 + 0.5)).abs() < 1e-12);
        let e = p.evaluate(&[], &mut sc);
        assert!(!e.feasible);
    }

    #[test]
    fn same_constraint_by_hand() {
        let same = LocationalConstraint {
            sensor: 0,
            actuator: 0,
            relation: Relation::Same,
        };
        // r0 carries both s0 and a0; r1 carries only s0.
        let robots = vec![
            robot("r0", [1.0, 0.0], [2.0, 0.0], [0.0; 3], 1.0, 1.0),
            robot("r1", [3.0, 0.0], [0.0, 0.0], [0.0; 3], 1.0, 1.0),
            robot("r2", [1.0, 0.0], [1.0, 0.0], [0.0; 3], 1.0, 1.0),
        ];
        let p = problem(&robots, &task([2.0, 0.0], [2.0, 0.0], vec![same]));
        let mut sc = Scratch::default();
        // {r0, r1}: sums met (s0 = 4, a0 = 2) but carriers supply only s0 = 1 < 2.
        let e = p.evaluate(&[0, 1], &mut sc);
        assert_eq!(e.sat_t, 1.0);
        assert_eq!(e.sat_c, 0.0);
        assert!(!e.feasible);
        assert!((e.p_feas - 0.5).abs() < 1e-12);
        // {r0, r2}: carriers supply s0 = 2, a0 = 3.
        let e = p.evaluate(&[0, 2], &mut sc);
        assert!(e.feasible);
        assert_eq!(e.p_feas, 1.0);
    }

    #[test]
    fn same_with_zero_side_requirement_is_trivial_on_that_side() {
        let same = LocationalConstraint {
            sensor: 0,
            actuator: 0,
            relation: Relation::Same,
        };
        // Requirement S0 = 1, A0 = 0: carriers must supply s0 = 1; none carries a0.
        let robots = vec![robot("r0", [1.0, 0.0], [0.0, 0.0], [0.0; 3], 1.0, 1.0)];
        let p = problem(&robots, &task([1.0, 0.0], [0.0, 0.0], vec![same]));
        let e = p.evaluate(&[0], &mut Scratch::default());
        assert_eq!(e.sat_c, 0.0, "no carrier of both supplies s0");
    }

    #[test]
    fn different_constraint_by_hand() {
        let diff = LocationalConstraint {
            sensor: 0,
            actuator: 0,
            relation: Relation::Different,
        };
        // Both r0 and r1 carry s0 and a0. Need S0 = 2, A0 = 2.
        let robots = vec![
            robot("r0", [2.0, 0.0], [1.0, 0.0], [0.0; 3], 1.0, 1.0),
            robot("r1", [1.0, 0.0], [2.0, 0.0], [0.0; 3], 1.0, 1.0),
            robot("r2", [3.0, 0.0], [3.0, 0.0], [0.0; 3], 1.0, 1.0),
        ];
        let p = problem(&robots, &task([2.0, 0.0], [2.0, 0.0], vec![diff]));
        let mut sc = Scratch::default();
        // r0 -> sensing side (2), r1 -> actuating side (2): satisfied.
        assert!(p.evaluate(&[0, 1], &mut sc).feasible);
        // r2 alone cannot be on both sides.
        let e = p.evaluate(&[2], &mut sc);
        assert_eq!(e.sat_t, 1.0);
        assert_eq!(e.sat_c, 0.0);
    }

    #[test]
    fn can_split_matches_brute_force() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_pcg::Pcg64::seed_from_u64(7);
        for case in 0..3000 {
            let k = rng.gen_range(0..9);
            let integral = case % 2 == 0;
            let items: Vec<(f64, f64)> = (0..k)
                .map(|_| {
                    if integral {
                        (rng.gen_range(1..4) as f64, rng.gen_range(1..4) as f64)
                    } else {
                        (rng.gen_range(0.1..3.0), rng.gen_range(0.1..3.0))
                    }
                })
                .collect();
            let ns = rng.gen_range(-1.0..8.0f64).round();
            let na = rng.gen_range(-1.0..8.0f64).round();
            let mut brute = false;
            for mask in 0u32..(1 << k) {
                let (mut s, mut a) = (0.0, 0.0);
                for (i, it) in items.iter().enumerate() {
                    if mask & (1 << i) != 0 {
                        s += it.0;
                    } else {
                        a += it.1;
                    }
                }
                if s >= ns - CAP_TOL && a >= na - CAP_TOL {
                    brute = true;
                    break;
                }
            }
            let mut v = items.clone();
            assert_eq!(can_split(ns, na, &mut v), brute, "{items:?} {ns} {na}");
        }
    }

    #[test]
    fn constraint_domination_rules() {
        let f = |p: Point, feas: bool, pf: f64| Evaluation {
            point: p,
            sat_t: 1.0,
            sat_c: 1.0,
            p_feas: pf,
            feasible: feas,
        };
        let a = f([1.0, 1.0, 1.0], true, 1.0);
        let b = f([2.0, 1.0, 1.0], true, 1.0);
        let c = f([0.0, 0.0, 1.0], false, 0.9);
        let d = f([0.0, 0.0, 1.0], false, 0.5);
        assert_eq!(compare(&a, &b), Cmp::First);
        assert_eq!(compare(&b, &a), Cmp::Second);
        assert_eq!(compare(&b, &c), Cmp::First, "feasible wins");
        assert_eq!(compare(&c, &d), Cmp::First, "higher P_feas wins");
        assert_eq!(compare(&d, &d), Cmp::Neither);
        let e = f([0.5, 2.0, 1.0], true, 1.0);
        assert_eq!(compare(&a, &e), Cmp::Neither);
    }

    #[test]
    fn archive_keeps_nondominated_feasible_once() {
        let f = |p: Point| Evaluation {
            point: p,
            sat_t: 1.0,
            sat_c: 1.0,
            p_feas: 1.0,
            feasible: true,
        };
        let mut a = Archive::new();
        assert!(a.offer(&[0], &f([2.0, 2.0, 1.0])));
        assert!(
            !a.offer(&[1], &f([2.0, 2.0, 1.0])),
            "equal vector kept once"
        );
        assert!(a.offer(&[2], &f([1.0, 3.0, 1.0])));
        assert!(a.offer(&[3], &f([1.0, 1.0, 1.0])), "dominates both");
        assert_eq!(a.len(), 1);
        assert_eq!(a.entries()[0].members, vec![3]);
        let mut inf = f([0.0, 0.0, 0.0]);
        inf.feasible = false;
        inf.p_feas = 0.9;
        assert!(!a.offer(&[4], &inf));
        assert_eq!(a.len(), 1);
    }
}
