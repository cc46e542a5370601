//! The cover searches of the moves: the cheapest (or the fewest, then the
//! cheapest) set of candidates whose extended rows cover one team's
//! requirement.
//!
//! Candidates that at least `most` others dominate (capped row `>=`, cost
//! `<=`; [`crate::core::exact::prune::survivors`]) are dropped (a cover
//! holding one leaves a dominator out, and the swap costs no more), the rest
//! taken cheapest first, depth-first, each branch cut when its cost reaches
//! the best so far or when some column's deficit exceeds what the members
//! left, at their best value there, can add. Exact within [`COVER_NODES`]
//! nodes; past them the best found (an improvement or none). The fewest
//! cover is the cheapest of no member, then of one, two, and so on: the
//! first found has the fewest.
//!
//! A search may leave out candidates other teams hold (`blocked`): the
//! dominance cut was made with them, so it is then a heuristic (a dropped
//! candidate's dominators may all be blocked), which is how the pair
//! re-staffing of [`super::reteam`] uses it.
use crate::core::exact::prune::survivors;
use crate::core::problem::{Problem, CAP_TOL};

/// Nodes one cover search may visit.
pub const COVER_NODES: usize = 20_000;

/// One team's candidates for cover searches of at most `most` members (see
/// the module docs), cheapest first.
pub struct Covers {
    /// Candidate indices.
    kept: Vec<usize>,
    /// Their rows on the team's columns, capped at the need, `w` wide.
    rows: Vec<f64>,
    costs: Vec<f64>,
    /// Per position, each column's largest value from there on.
    top: Vec<f64>,
    need: Vec<f64>,
    w: usize,
}

impl Covers {
    /// The candidates of `pool` for covers of `need` on `columns` by at most
    /// `most` members.
    pub fn new(
        problem: &Problem,
        pool: &[usize],
        columns: &[usize],
        need: &[f64],
        most: usize,
    ) -> Self {
        let need: Vec<f64> = columns.iter().map(|&k| need[k]).collect();
        let kept = survivors(problem, pool, columns, &need, most, false);
        let w = columns.len();
        let rows: Vec<f64> = kept
            .iter()
            .flat_map(|&i| {
                let row = problem.ext_row(i);
                columns.iter().zip(&need).map(move |(&k, &d)| row[k].min(d))
            })
            .collect();
        let costs: Vec<f64> = kept.iter().map(|&i| problem.cost_of(i)).collect();
        let mut top = vec![0.0f64; (kept.len() + 1) * w];
        for at in (0..kept.len()).rev() {
            for j in 0..w {
                top[at * w + j] = top[(at + 1) * w + j].max(rows[at * w + j]);
            }
        }
        Covers {
            kept,
            rows,
            costs,
            top,
            need,
            w,
        }
    }

    /// The cheapest cover by at most `most` candidates, none of them
    /// `blocked` (by candidate index), costing less than `below`, with its
    /// cost (`None`: none found).
    pub fn cheapest(
        &self,
        most: usize,
        below: f64,
        blocked: Option<&[bool]>,
    ) -> Option<(f64, Vec<u32>)> {
        let mut dfs = self.dfs(most, below, blocked);
        dfs.down(0, most, 0.0);
        let &(cost, at) = dfs.best_at[most].as_ref()?;
        Some((cost, self.members(&dfs.found[at])))
    }

    /// Entry `s` for `s` in `0..=most`: the cheapest cover by at most `s`
    /// candidates, none of them `blocked`, costing less than `below` (`None`:
    /// none found). Each size searches below the size before (a cover no
    /// cheaper adds nothing). One search for all sizes, cut at each depth by
    /// the best of one member more, cut too loosely near the root (whole
    /// solves took more instructions with it, `results/interior.md`).
    pub fn table(
        &self,
        most: usize,
        below: f64,
        blocked: Option<&[bool]>,
    ) -> Vec<Option<(f64, Vec<u32>)>> {
        let mut out: Vec<Option<(f64, Vec<u32>)>> = Vec::with_capacity(most + 1);
        for s in 0..=most {
            let last = out.last().cloned().flatten();
            let bound = last.as_ref().map_or(below, |l| l.0);
            out.push(self.cheapest(s, bound, blocked).or(last));
        }
        out
    }

    /// The cover by the fewest candidates, at most `most`, none of them
    /// `blocked`, the cheapest of those, with its cost (`None`: none found).
    pub fn fewest(&self, most: usize, blocked: Option<&[bool]>) -> Option<(f64, Vec<u32>)> {
        let mut dfs = self.dfs(most, f64::INFINITY, blocked);
        for size in 0..=most {
            dfs.down(0, size, 0.0);
            if let Some(&(cost, at)) = dfs.best_at[size].as_ref() {
                return Some((cost, self.members(&dfs.found[at])));
            }
            if dfs.nodes > COVER_NODES {
                break;
            }
        }
        None
    }

    fn dfs(&self, most: usize, below: f64, blocked: Option<&[bool]>) -> Dfs<'_> {
        let skip = match blocked {
            Some(b) => self.kept.iter().map(|&i| b[i]).collect(),
            None => vec![false; self.kept.len()],
        };
        let w = self.w;
        let mut stack = vec![0.0; (most + 2) * w];
        stack[..w].copy_from_slice(&self.need);
        Dfs {
            rows: &self.rows,
            costs: &self.costs,
            top: &self.top,
            skip,
            w,
            bound: vec![below; most + 2],
            best_at: vec![None; most + 1],
            found: Vec::new(),
            stack,
            path: Vec::new(),
            nodes: 0,
        }
    }

    /// The candidates at the kept positions `path`, sorted.
    fn members(&self, path: &[usize]) -> Vec<u32> {
        let mut set: Vec<u32> = path.iter().map(|&at| self.kept[at] as u32).collect();
        set.sort_unstable();
        set
    }
}

/// The depth-first search over the kept candidates (capped rows `w` wide,
/// cheapest first).
struct Dfs<'a> {
    rows: &'a [f64],
    costs: &'a [f64],
    /// Per position, each column's largest value from there on.
    top: &'a [f64],
    /// Per position, whether the candidate is left out.
    skip: Vec<bool>,
    w: usize,
    /// Entry `j`: the least cost of a cover by at most `j` members known
    /// (else the bound asked for); non-increasing in `j`.
    bound: Vec<f64>,
    /// Entry `j`: that cover's cost and index in `found`.
    best_at: Vec<Option<(f64, usize)>>,
    /// The covers found, as kept positions.
    found: Vec<Vec<usize>>,
    /// The deficits at each depth, `w` wide.
    stack: Vec<f64>,
    path: Vec<usize>,
    nodes: usize,
}

impl Dfs<'_> {
    /// Extends the path (cost `cost`, deficits at its depth of the stack) by
    /// at most `left` candidates from position `from` on.
    fn down(&mut self, from: usize, left: usize, cost: f64) {
        self.nodes += 1;
        let (w, depth) = (self.w, self.path.len());
        let deficit = &self.stack[depth * w..(depth + 1) * w];
        if deficit.iter().all(|&d| d <= CAP_TOL) {
            if cost < self.bound[depth] {
                self.found.push(self.path.clone());
                for j in depth..self.best_at.len() {
                    if cost < self.bound[j] {
                        self.bound[j] = cost;
                        self.best_at[j] = Some((cost, self.found.len() - 1));
                    }
                }
            }
            return;
        }
        for at in from..self.costs.len() {
            // A cover through here has at least depth + 1 members.
            let deficit = &self.stack[depth * w..(depth + 1) * w];
            if left == 0
                || self.nodes > COVER_NODES
                || cost + self.costs[at] >= self.bound[depth + 1]
            {
                return;
            }
            // The rest cannot make up a deficit even at their best value.
            let top = &self.top[at * w..(at + 1) * w];
            if deficit
                .iter()
                .zip(top)
                .any(|(&d, &v)| d > left as f64 * v + CAP_TOL)
            {
                return;
            }
            let row = &self.rows[at * w..(at + 1) * w];
            if self.skip[at]
                || !deficit
                    .iter()
                    .zip(row)
                    .any(|(&d, &v)| d > CAP_TOL && v > 0.0)
            {
                continue;
            }
            let (here, below) = self.stack.split_at_mut((depth + 1) * w);
            for ((n, &d), &v) in below[..w].iter_mut().zip(&here[depth * w..]).zip(row) {
                *n = (d - v).max(0.0);
            }
            self.path.push(at);
            self.down(at + 1, left - 1, cost + self.costs[at]);
            self.path.pop();
        }
    }
}
