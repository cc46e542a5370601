//! The coalition problem over the filtered candidates: objectives and the
//! feasibility degree (paper eqs. 24-27). What an evaluation gives and constraint
//! domination are in [`evaluation`], the `different` constraints' split check in
//! [`split`], the column sums in `sums`; the repository ([`super::archive`]) is
//! re-exported here.
//!
//! A coalition is handed around as a sorted list of candidate indices (`&[u32]`): at
//! thousands of candidates and coalitions of a few dozen members this is what keeps
//! one evaluation at about a microsecond, whatever the optimizer's own representation.
pub mod evaluation;
pub mod split;
mod sums;
#[cfg(test)]
mod tests;

pub use super::archive::{Archive, Entry};
pub use evaluation::{compare, Cmp, Evaluation, FeasibilityWeights, Thresholds};
pub use split::{can_split, CAP_TOL};

use super::model::{Coverage, Relation, Robot, Task};
use super::pareto::Point;
use super::teams::{ExtRows, TeamScratch, TeamStats, Teams, SEARCH_BUDGET};
use sums::Planes;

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
    /// Index of each candidate in the robots slice the problem was built from.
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
        let (constraints, ew) = constraints_of(task, r, dims);
        let same = || constraints.iter().filter(|c| c.relation == Relation::Same);
        let mut ext_req = req.clone();
        for c in same() {
            ext_req.push(req[c.s]);
            ext_req.push(req[c.a]);
        }
        let ext_positive = (0..ew).filter(|&k| ext_req[k] > 0.0).collect();
        let same_cols: Vec<usize> = same().map(|c| c.col).collect();
        let teams = match task.coverage {
            Coverage::Subtasks => Teams::new(task, ew, dims, &same_cols),
            Coverage::Task => None,
        };
        let mut rows = Rows::with_capacity(candidates.len(), ew);
        for &i in candidates {
            rows.push(&robots[i], task, (r, dims), &constraints);
        }
        Problem {
            planes: std::sync::OnceLock::new(),
            ids: rows.ids,
            source: candidates.to_vec(),
            dims,
            ext: rows.ext,
            ew,
            ext_req,
            ext_positive,
            time: rows.time,
            cost: rows.cost,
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

    /// Index of candidate `i` in the robots slice the problem was built from.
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
        sums::gather(&self.ext, self.ew, members, sums)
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

impl ExtRows for Problem {
    fn candidates(&self) -> usize {
        self.len()
    }

    fn ext_row(&self, i: usize) -> &[f64] {
        Problem::ext_row(self, i)
    }
}

/// The task's locational constraints over the capability dimensions (`r`
/// sensing kinds, `dims` in all) and the extended row width: every `same`
/// constraint adds two carrier columns after the capabilities.
fn constraints_of(task: &Task, r: usize, dims: usize) -> (Vec<Constraint>, usize) {
    let mut constraints = Vec::with_capacity(task.locational_constraints.len());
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
    (constraints, ew)
}

/// The candidates' data, one entry (or extended row) per candidate.
struct Rows {
    ext: Vec<f64>,
    time: Vec<f64>,
    cost: Vec<f64>,
    ids: Vec<String>,
}

impl Rows {
    fn with_capacity(n: usize, ew: usize) -> Rows {
        Rows {
            ext: Vec::with_capacity(n * ew),
            time: Vec::with_capacity(n),
            cost: Vec::with_capacity(n),
            ids: Vec::with_capacity(n),
        }
    }

    /// Appends robot `rb`: its extended row (capabilities, `r` sensing kinds of
    /// `dims`, then per `same` constraint its two amounts as a carrier, 0 for a
    /// non-carrier), its arrival time at the task's target, cost and id.
    fn push(
        &mut self,
        rb: &Robot,
        task: &Task,
        (r, dims): (usize, usize),
        constraints: &[Constraint],
    ) {
        let ext = &mut self.ext;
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
        self.time.push(rb.travel_time(task.target));
        self.cost.push(rb.cost);
        self.ids.push(rb.id.clone());
    }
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
