//! A coalition under the moves of [`super`]: drop, swap, advance, the drop
//! or swap with the teams assigned anew, and the move later and cheaper.
use super::{Context, DELAY_SCAN, REGROUP_NODES, REGROUP_TRIES, SEARCH_BUDGET_INNER};
use crate::core::problem::{Problem, Scratch, CAP_TOL};
use std::collections::HashMap;

/// Team checks made by one pass: the members (sorted) and their teams when
/// they can be staffed.
pub(super) type Known = HashMap<Vec<u32>, Option<Vec<u16>>>;

/// A coalition under moves: its members and their teams, each team's
/// extended sums.
pub(super) struct Moves<'c, 'a> {
    ctx: &'c Context<'a>,
    members: Vec<u32>,
    teams: Vec<u16>,
    sums: Vec<Vec<f64>>,
    inside: Vec<bool>,
    /// Whether the drop and the swap with the teams assigned anew apply.
    regroup: bool,
}

impl<'c, 'a> Moves<'c, 'a> {
    pub(super) fn new(
        ctx: &'c Context<'a>,
        members: Vec<u32>,
        teams: Vec<u16>,
        regroup: bool,
    ) -> Self {
        let p = ctx.problem;
        let width = p.ext_requirement().len();
        let mut sums = vec![vec![0.0; width]; ctx.columns.len()];
        let mut inside = vec![false; p.len()];
        for (&m, &t) in members.iter().zip(&teams) {
            for (s, r) in sums[t as usize].iter_mut().zip(p.ext_row(m as usize)) {
                *s += r;
            }
            inside[m as usize] = true;
        }
        Moves {
            ctx,
            members,
            teams,
            sums,
            inside,
            regroup,
        }
    }

    fn problem(&self) -> &'a Problem {
        self.ctx.problem
    }

    /// The coalition's time: its latest member's arrival.
    fn time(&self) -> f64 {
        self.problem().objectives(&self.members)[0]
    }

    /// The members with their teams.
    pub(super) fn pairs(&self) -> Vec<(u32, u16)> {
        self.members
            .iter()
            .copied()
            .zip(self.teams.iter().copied())
            .collect()
    }

    /// The members, sorted.
    pub(super) fn sorted_members(&self) -> Vec<u32> {
        let mut m = self.members.clone();
        m.sort_unstable();
        m
    }

    /// Drops and swaps under the coalition's time until none applies (those
    /// with the teams assigned anew last, when enabled); true when one did.
    pub(super) fn settle(&mut self, scratch: &mut Scratch, known: &mut Known) -> bool {
        let time = self.time();
        let mut moved = false;
        while self.drop_one()
            || self.swap_one(time)
            || (self.regroup && self.regroup_one(time, scratch, known))
        {
            moved = true;
        }
        moved
    }

    /// Replaces the latest member by the cheapest candidate arriving strictly
    /// earlier that keeps its team covering; false when there is none.
    pub(super) fn advance(&mut self) -> bool {
        let p = self.problem();
        let Some(j) = (0..self.members.len()).max_by(|&a, &b| {
            let (ma, mb) = (self.members[a] as usize, self.members[b] as usize);
            p.time_of(ma).total_cmp(&p.time_of(mb)).then(ma.cmp(&mb))
        }) else {
            return false;
        };
        let (m, t) = (self.members[j], self.teams[j] as usize);
        let before = p.time_of(m as usize);
        let found = self.ctx.by_cost.iter().copied().find(|&r| {
            !self.inside[r as usize] && p.time_of(r as usize) < before && self.covers(t, m, Some(r))
        });
        match found {
            Some(r) => {
                self.apply(j, Some(r));
                true
            }
            None => false,
        }
    }

    /// Replaces a member by the first candidate arriving after the
    /// coalition's time that costs less and keeps the member's team covering
    /// (the dearest such member), among the next [`DELAY_SCAN`] arrivals;
    /// false when there is none.
    pub(super) fn delay(&mut self) -> bool {
        let p = self.problem();
        let time = self.time();
        let order = &self.ctx.by_arrival;
        let from = order.partition_point(|&r| p.time_of(r as usize) <= time);
        let dearest = self.dearest_first();
        for &r in order[from..].iter().take(DELAY_SCAN) {
            if self.inside[r as usize] {
                continue;
            }
            let cost_r = p.cost_of(r as usize);
            let found = dearest.iter().copied().find(|&j| {
                let m = self.members[j];
                p.cost_of(m as usize) > cost_r && self.covers(self.teams[j] as usize, m, Some(r))
            });
            if let Some(j) = found {
                self.apply(j, Some(r));
                return true;
            }
        }
        false
    }

    /// Whether team `t` still covers its requirement with `out` leaving it
    /// and `join` (when given) joining it.
    fn covers(&self, t: usize, out: u32, join: Option<u32>) -> bool {
        let p = self.problem();
        let (sums, need) = (&self.sums[t], p.team_requirement(t));
        covers_after(p, sums, need, &self.ctx.columns[t], out, join)
    }

    /// Positions of the members, dearest first.
    fn dearest_first(&self) -> Vec<usize> {
        let p = self.problem();
        let mut order: Vec<usize> = (0..self.members.len()).collect();
        order.sort_by(|&a, &b| {
            let (ma, mb) = (self.members[a] as usize, self.members[b] as usize);
            p.cost_of(mb).total_cmp(&p.cost_of(ma)).then(ma.cmp(&mb))
        });
        order
    }

    /// Candidates outside the coalition cheaper than member `m` arriving by
    /// `time`, cheapest first.
    fn cheaper_than(&self, m: u32, time: f64) -> impl Iterator<Item = u32> + '_ {
        let p = self.problem();
        let cost_m = p.cost_of(m as usize);
        self.ctx
            .by_cost
            .iter()
            .copied()
            .take_while(move |&r| p.cost_of(r as usize) < cost_m)
            .filter(move |&r| !self.inside[r as usize] && p.time_of(r as usize) <= time)
    }

    /// Drops the dearest member its team can do without (never the last one).
    fn drop_one(&mut self) -> bool {
        if self.members.len() <= 1 {
            return false;
        }
        for j in self.dearest_first() {
            let (m, t) = (self.members[j], self.teams[j] as usize);
            if self.covers(t, m, None) {
                self.apply(j, None);
                return true;
            }
        }
        false
    }

    /// Swaps the dearest member that has a cheaper replacement arriving by
    /// `time` for the cheapest one.
    fn swap_one(&mut self, time: f64) -> bool {
        for j in self.dearest_first() {
            let (m, t) = (self.members[j], self.teams[j] as usize);
            let found = self
                .cheaper_than(m, time)
                .find(|&r| self.covers(t, m, Some(r)));
            if let Some(r) = found {
                self.apply(j, Some(r));
                return true;
            }
        }
        false
    }

    /// The drop or the swap with the teams assigned anew: the dearest member
    /// whose leaving, alone or for a cheaper candidate arriving by `time`
    /// (the cheapest first, at most [`REGROUP_TRIES`] of them passing the
    /// aggregate check), leaves members the team check can staff. None once
    /// the pass's checks (in `scratch`) have searched [`REGROUP_NODES`] nodes.
    fn regroup_one(&mut self, time: f64, scratch: &mut Scratch, known: &mut Known) -> bool {
        let p = self.problem();
        let need = p.ext_requirement();
        let total: Vec<f64> = (0..need.len())
            .map(|k| self.sums.iter().map(|s| s[k]).sum())
            .collect();
        // The aggregate check: the coalition's sums cover the teams' total.
        let aggregate = |out: u32, join: Option<u32>| {
            covers_after(p, &total, need, p.ext_positive(), out, join)
        };
        // The pass's team checks share one budget of search nodes.
        if scratch.teams_mut().stats.nodes >= REGROUP_NODES {
            return false;
        }
        let alone = self.members.len() <= 1;
        for j in self.dearest_first() {
            let m = self.members[j];
            let joins = (!alone)
                .then_some(None)
                .into_iter()
                .chain(self.cheaper_than(m, time).map(Some))
                .filter(|&r| aggregate(m, r))
                .take(REGROUP_TRIES)
                .collect::<Vec<_>>();
            for join in joins {
                let mut next: Vec<u32> = self.members.iter().copied().filter(|&x| x != m).collect();
                next.extend(join);
                next.sort_unstable();
                let staffed = known
                    .entry(next.clone())
                    .or_insert_with(|| p.assign_within(&next, scratch, SEARCH_BUDGET_INNER))
                    .clone();
                if let Some(teams) = staffed {
                    *self = Moves::new(self.ctx, next, teams, true);
                    return true;
                }
            }
        }
        false
    }

    /// Member `j` leaves (for `join`, in its team, when given).
    fn apply(&mut self, j: usize, join: Option<u32>) {
        let p = self.problem();
        let (m, t) = (self.members[j], self.teams[j] as usize);
        for (s, r) in self.sums[t].iter_mut().zip(p.ext_row(m as usize)) {
            *s -= r;
        }
        self.inside[m as usize] = false;
        match join {
            Some(r) => {
                for (s, x) in self.sums[t].iter_mut().zip(p.ext_row(r as usize)) {
                    *s += x;
                }
                self.inside[r as usize] = true;
                self.members[j] = r;
            }
            None => {
                self.members.swap_remove(j);
                self.teams.swap_remove(j);
            }
        }
    }
}

/// Whether extended sums `sums` still cover `need` on `columns` with `out`'s
/// row taken away and `join`'s (when given) added.
fn covers_after(
    p: &Problem,
    sums: &[f64],
    need: &[f64],
    columns: &[usize],
    out: u32,
    join: Option<u32>,
) -> bool {
    let row_out = p.ext_row(out as usize);
    let row_in = join.map(|j| p.ext_row(j as usize));
    columns.iter().all(|&k| {
        let add = row_in.map_or(0.0, |r| r[k]);
        sums[k] - row_out[k] + add >= need[k] - CAP_TOL
    })
}
