//! Pass 3 of [`super`]: every team, and every two teams together, of every
//! coalition re-staffed by the cheapest covers of their requirements.
//!
//! For a coalition of time `τ` and cost `c`, each team's candidates are those
//! arriving by `τ` that cost less than `c`, the coalition's members included
//! ([`Covers`], built once per team and coalition; a search leaves out the
//! members of the teams it does not re-staff). First each team alone is
//! replaced by the cheapest cover of at most as many members, then each two
//! teams together by the cheapest pair of disjoint covers of at most as many
//! members in all ([`best_pair`]): the exchanges across two teams that the
//! single moves and a single team's re-staffing cannot make (in the
//! coverage-`subtasks` fronts measured, most coalitions next to the exact
//! front were two or three members away from it, some serving the other
//! team). Each against the coalition as the earlier steps left it; a
//! coalition with a team replaced goes through the moves of pass 2 once more
//! and is offered.
use super::cover::Covers;
use super::moves::{Known, Moves};
use super::{offer, Context};
use crate::core::archive::Archive;
use crate::core::problem::{Scratch, CAP_TOL};

/// Pass 3 of the module docs over every coalition of `archive` with known
/// teams; returns how many coalitions it offered.
pub(super) fn reteam(ctx: &Context, archive: &mut Archive) -> usize {
    let problem = ctx.problem;
    let mut scratch = Scratch::default();
    let mut known = Known::default();
    let mut offered = 0;
    for (members, teams) in ctx.starts(archive) {
        if ctx.late() {
            break;
        }
        if teams.len() != members.len() {
            continue;
        }
        let [time, cost, _] = problem.objectives(&members);
        let size = members.len();
        let mut pairs: Vec<(u32, u16)> = members.into_iter().zip(teams).collect();
        // Every team's candidates, once per coalition: those arriving by its
        // time that cost less than it, its members included. A search leaves
        // out the members of the teams it does not re-staff; fewer than
        // `size` of them, so the dominance cut at `size` stays exact.
        let pool: Vec<usize> = (0..problem.len())
            .filter(|&i| problem.time_of(i) <= time && problem.cost_of(i) < cost)
            .collect();
        let covers: Vec<Covers> = (0..ctx.columns.len())
            .map(|t| {
                let need = problem.team_requirement(t);
                Covers::new(problem, &pool, &ctx.columns[t], need, size)
            })
            .collect();
        let mut improved = false;
        for t in 0..covers.len() {
            improved |= restaff(ctx, &covers, &mut pairs, &[t]);
        }
        for a in 0..covers.len() {
            for b in a + 1..covers.len() {
                improved |= restaff(ctx, &covers, &mut pairs, &[a, b]);
            }
        }
        if !improved {
            continue;
        }
        let (members, teams): (Vec<u32>, Vec<u16>) = pairs.into_iter().unzip();
        let mut mv = Moves::new(ctx, members, teams, true);
        mv.settle(&mut scratch, &mut known);
        offered += usize::from(offer(problem, archive, mv.pairs(), &mut scratch));
    }
    offered
}

/// What [`restaff`] replaces teams by: per team, its new members.
type Staff = Vec<Vec<u32>>;

/// Replaces the teams `which` (one or two) of `pairs` (members and teams) by
/// cheaper covers of at most as many members in all, from `covers` less the
/// other teams' members, when it finds them; true when it did.
fn restaff(ctx: &Context, covers: &[Covers], pairs: &mut Vec<(u32, u16)>, which: &[usize]) -> bool {
    let p = ctx.problem;
    let mut blocked = vec![false; p.len()];
    let (mut size, mut cost) = (0, 0.0);
    for &(m, u) in pairs.iter() {
        if which.contains(&(u as usize)) {
            size += 1;
            cost += p.cost_of(m as usize);
        } else {
            blocked[m as usize] = true;
        }
    }
    if size == 0 {
        // Teams with no members (sub-tasks that need nothing) cost nothing.
        return false;
    }
    let found = match which {
        [t] => covers[*t]
            .cheapest(size, cost, Some(&blocked))
            .map(|(c, set)| (c, vec![set])),
        [a, b] => best_pair(&covers[*a], &covers[*b], size, cost, &blocked),
        _ => None,
    };
    let Some((_, staff)) = found.filter(|f| f.0 < cost - CAP_TOL) else {
        return false;
    };
    pairs.retain(|q| !which.contains(&(q.1 as usize)));
    for (&t, set) in which.iter().zip(staff) {
        pairs.extend(set.into_iter().map(|m| (m, t as u16)));
    }
    pairs.sort_unstable();
    true
}

/// The cheapest covers of two teams (`ca`, `cb`) by at most `size` members
/// in all, none `blocked`, costing less than `cost` together, when found.
/// Each team's cheapest cover by `s` members or fewer, for every split of
/// `size`, bounds the split's cost; splits are taken least bound first, and
/// the first whose covers are disjoint is the pair's optimum. Where they
/// overlap, one team keeps its cover and the other is covered from the
/// candidates left (both ways), and the next split is tried while its bound
/// is below the best found.
fn best_pair(
    ca: &Covers,
    cb: &Covers,
    size: usize,
    cost: f64,
    blocked: &[bool],
) -> Option<(f64, Staff)> {
    // Entry s: the cheapest cover by at most s members.
    let (ta, tb) = (
        ca.table(size - 1, cost, Some(blocked)),
        cb.table(size - 1, cost, Some(blocked)),
    );
    let mut splits: Vec<(f64, usize)> = (1..size)
        .filter_map(|s| Some((ta[s].as_ref()?.0 + tb[size - s].as_ref()?.0, s)))
        .collect();
    splits.sort_by(|x, y| x.0.total_cmp(&y.0).then(x.1.cmp(&y.1)));
    let mut best: Option<(f64, Staff)> = None;
    for (bound, s) in splits {
        let limit = best.as_ref().map_or(cost, |b| b.0);
        let (Some(xa), Some(xb)) = (&ta[s], &tb[size - s]) else {
            continue;
        };
        if bound >= limit {
            break;
        }
        if xa.1.iter().all(|m| xb.1.binary_search(m).is_err()) {
            return Some((bound, vec![xa.1.clone(), xb.1.clone()]));
        }
        for (kept, other, a_kept) in [(xa, cb, true), (xb, ca, false)] {
            let limit = best.as_ref().map_or(cost, |b| b.0);
            let mut left = blocked.to_vec();
            kept.1.iter().for_each(|&m| left[m as usize] = true);
            let most = size - kept.1.len();
            if let Some((c, set)) = other.cheapest(most, limit - kept.0, Some(&left)) {
                let staff = if a_kept {
                    vec![kept.1.clone(), set]
                } else {
                    vec![set, kept.1.clone()]
                };
                best = Some((kept.0 + c, staff));
            }
        }
    }
    best
}

#[cfg(test)]
mod tests {
    use crate::core::generate::generate;
    use crate::core::solve::{solve, SolverConfig};

    /// Two sub-tasks that need nothing have empty teams: re-staffing the
    /// pair has no member to work with (it once searched covers of
    /// `usize::MAX` members and never ended).
    #[test]
    fn sub_tasks_that_need_nothing_end_with_an_answer() {
        let mut s = generate(50, 3, 2);
        let (r, d) = (s.robots[0].sensing.len(), s.robots[0].actuating.len());
        let mut need = vec![0.0; r];
        need[0] = 1.0;
        for (k, st) in s.task.subtasks.iter_mut().enumerate() {
            st.sensing = if k == 0 { need.clone() } else { vec![0.0; r] };
            st.actuating = vec![0.0; d];
        }
        assert!(s.task.subtasks.len() >= 3);
        s.task.locational_constraints.clear();
        let out = solve(&s.robots, &s.task, &SolverConfig::default());
        let sel = out
            .selected
            .expect("one robot with sensing kind 0 covers the task");
        assert!(sel.robot_count >= 1);
    }
}
