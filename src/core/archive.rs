//! The repository (REP) of a run: the feasible non-dominated coalitions found
//! so far, with the best infeasible one while none is known.
use super::pareto::{dominates, same_point, weakly_dominates, Point};
use super::problem::evaluation::Evaluation;

/// A coalition with its evaluation.
#[derive(Debug, Clone, PartialEq)]
pub struct Entry {
    /// Sorted candidate indices.
    pub members: Vec<u32>,
    /// Its evaluation.
    pub eval: Evaluation,
    /// Coverage `subtasks`: the team of every member (in `members` order) that an
    /// optimizer found feasible, when it kept them; empty otherwise (then
    /// [`crate::core::problem::Problem::assign`] finds teams).
    pub teams: Vec<u16>,
}

/// The repository (REP): the non-dominated feasible coalitions found so far, each
/// objective vector once, plus the best infeasible coalition seen (by `P_feas`, then
/// fewer robots) that guides the search while nothing feasible is known.
#[derive(Debug, Default, Clone)]
pub struct Archive {
    entries: Vec<Entry>,
    best_infeasible: Option<Entry>,
    version: u64,
}

impl Archive {
    /// An empty archive.
    pub fn new() -> Self {
        Self::default()
    }

    /// Offers a coalition; returns true when it entered the front.
    pub fn offer(&mut self, members: &[u32], eval: &Evaluation) -> bool {
        self.offer_with_teams(members, eval, &[])
    }

    /// [`Archive::offer`] with the coalition's sub-task teams (see [`Entry::teams`];
    /// empty when unknown).
    pub fn offer_with_teams(&mut self, members: &[u32], eval: &Evaluation, teams: &[u16]) -> bool {
        if !eval.feasible {
            let better = match &self.best_infeasible {
                None => true,
                Some(b) => {
                    eval.p_feas > b.eval.p_feas + 1e-12
                        || ((eval.p_feas - b.eval.p_feas).abs() <= 1e-12
                            && eval.point[2] < b.eval.point[2])
                }
            };
            if better && self.entries.is_empty() {
                self.best_infeasible = Some(Entry {
                    members: members.to_vec(),
                    eval: *eval,
                    teams: Vec::new(),
                });
                self.version += 1;
            }
            return false;
        }
        if self
            .entries
            .iter()
            .any(|e| weakly_dominates(&e.eval.point, &eval.point))
        {
            return false;
        }
        self.entries.retain(|e| {
            !dominates(&eval.point, &e.eval.point) && !same_point(&eval.point, &e.eval.point)
        });
        self.entries.push(Entry {
            members: members.to_vec(),
            eval: *eval,
            teams: teams.to_vec(),
        });
        self.best_infeasible = None;
        self.version += 1;
        true
    }

    /// The feasible non-dominated coalitions.
    pub fn entries(&self) -> &[Entry] {
        &self.entries
    }

    /// The best infeasible coalition, while the front is empty.
    pub fn best_infeasible(&self) -> Option<&Entry> {
        self.best_infeasible.as_ref()
    }

    /// Changes whenever the content changes (for caching a ranking).
    pub fn version(&self) -> u64 {
        self.version
    }

    /// The objective vectors of the front.
    pub fn points(&self) -> Vec<Point> {
        self.entries.iter().map(|e| e.eval.point).collect()
    }

    /// Number of feasible coalitions on the front.
    pub fn len(&self) -> usize {
        self.entries.len()
    }

    /// True when no feasible coalition is known.
    pub fn is_empty(&self) -> bool {
        self.entries.is_empty()
    }
}
