//! Pass 0 of [`super`]: the front's time-count corners.
//!
//! For every count `k` below the fastest coalition's, the coalition of at
//! most `k` members that arrives first is a corner of the front (nothing of
//! `k` or fewer members is faster). The search, pulled towards the extremes
//! and towards cheap coalitions, often misses them. The earliest time by which
//! `k` members can do the task is bisected over the arrival order, each step
//! a greedy smallest cover of the candidates that arrive by then
//! ([`greedy_cover_by`]); the coalition found is offered, and the moves of
//! the later passes make it cheaper.
//!
//! What it gives up: the greedy cover is no proof, so a step it cannot staff
//! with `k` members counts as too early (the corner found may be later than
//! the exact one), and bisection assumes that a later bound never needs more
//! members (true of the fewest members, not always of the greedy cover).
use super::cover::Covers;
use super::{offer, Context};
use crate::core::archive::Archive;
use crate::core::problem::Scratch;
use std::collections::HashMap;

/// Pass 0 of the module docs; returns how many coalitions it offered.
pub(super) fn ladder(ctx: &Context, archive: &mut Archive) -> usize {
    let p = ctx.problem;
    let points: Vec<(f64, usize)> = archive
        .entries()
        .iter()
        .map(|e| (e.eval.point[0], e.members.len()))
        .collect();
    let Some(&(fastest, _)) = points.iter().min_by(|a, b| a.0.total_cmp(&b.0)) else {
        return 0;
    };
    let above = points
        .iter()
        .filter(|q| q.0 <= fastest)
        .map(|q| q.1)
        .min()
        .unwrap_or(0);
    let fewest = points.iter().map(|q| q.1).min().unwrap_or(0);
    let times: Vec<f64> = p.by_arrival().iter().map(|&i| p.time_of(i)).collect();
    // The fewest members by each bound tried (at most `above - 1`).
    let mut memo: HashMap<usize, Option<Vec<(u32, u16)>>> = HashMap::new();
    let mut at = |pos: usize| -> Option<Vec<(u32, u16)>> {
        memo.entry(pos)
            .or_insert_with(|| staff(ctx, times[pos], above.saturating_sub(1)))
            .clone()
    };
    // Below the fewest known: while the whole pool can be staffed.
    let last = times.partition_point(|&t| t <= p.thresholds.max_time);
    let Some(last) = last.checked_sub(1) else {
        return 0;
    };
    let low = at(last).map_or(fewest, |s| s.len().min(fewest));
    let mut found: Vec<Vec<(u32, u16)>> = Vec::new();
    for k in (low..above).rev() {
        if ctx.late() {
            break;
        }
        // Known: a coalition of at most k members by `known`.
        let known = points
            .iter()
            .filter(|q| q.1 <= k)
            .map(|q| q.0)
            .fold(f64::INFINITY, f64::min);
        let lo = times.partition_point(|&t| t <= fastest);
        let hi = times.partition_point(|&t| t < known).min(last + 1);
        found.extend(first_within(&mut at, lo, hi, k));
    }
    let mut scratch = Scratch::default();
    let mut offered = 0;
    for pairs in found {
        offered += usize::from(offer(p, archive, pairs, &mut scratch));
    }
    offered
}

/// The staffing (`at`) of the first position in `lo..hi` that `at` staffs
/// with at most `k` members, by bisection.
fn first_within(
    at: &mut impl FnMut(usize) -> Option<Vec<(u32, u16)>>,
    mut lo: usize,
    mut hi: usize,
    k: usize,
) -> Option<Vec<(u32, u16)>> {
    let mut best = None;
    while lo < hi {
        let mid = lo + (hi - lo) / 2;
        match at(mid).filter(|s| s.len() <= k) {
            Some(s) => {
                best = Some(s);
                hi = mid;
            }
            None => lo = mid + 1,
        }
    }
    best
}

/// At most `k` members arriving by `by`, with their teams (`None`: none
/// found). Each team's fewest cover alone ([`Covers::fewest`]) bounds the count
/// from below and answers when the covers share no member; else the teams are
/// staffed one after the other, each by the fewest candidates the earlier
/// ones left, in every order of the teams (up to four; else each rotation),
/// until an order meets the bound; the fewest in all is kept.
fn staff(ctx: &Context, by: f64, k: usize) -> Option<Vec<(u32, u16)>> {
    let p = ctx.problem;
    let pool: Vec<usize> = (0..p.len()).filter(|&i| p.time_of(i) <= by).collect();
    // Fewer than k members are left out of any search below, so the
    // dominance cut at k stays exact.
    let covers: Vec<Covers> = (0..ctx.columns.len())
        .map(|t| Covers::new(p, &pool, &ctx.columns[t], p.team_requirement(t), k))
        .collect();
    let mut alone = Vec::with_capacity(covers.len());
    for c in &covers {
        alone.push(c.fewest(k, None)?.1);
    }
    let bound: usize = alone.iter().map(Vec::len).sum();
    if bound > k {
        return None;
    }
    let mut pairs: Vec<(u32, u16)> = alone
        .into_iter()
        .enumerate()
        .flat_map(|(t, set)| set.into_iter().map(move |m| (m, t as u16)))
        .collect();
    pairs.sort_unstable();
    if pairs.windows(2).all(|w| w[0].0 != w[1].0) {
        return Some(pairs);
    }
    let mut best: Option<Vec<(u32, u16)>> = None;
    for order in orders(covers.len()) {
        let cap = best.as_ref().map_or(k, |b| b.len().saturating_sub(1));
        if cap < bound {
            break;
        }
        best = in_order(p.len(), &covers, &order, cap).or(best);
    }
    best
}

/// The teams staffed in `order`, each by the fewest candidates of its
/// `covers` the earlier ones left (`n` candidates in all), at most `cap`
/// members in all (`None`: more needed).
fn in_order(n: usize, covers: &[Covers], order: &[usize], cap: usize) -> Option<Vec<(u32, u16)>> {
    let mut used = vec![false; n];
    let mut pairs: Vec<(u32, u16)> = Vec::new();
    for &t in order {
        let most = cap.checked_sub(pairs.len())?;
        let (_, set) = covers[t].fewest(most, Some(&used))?;
        for m in set {
            used[m as usize] = true;
            pairs.push((m, t as u16));
        }
    }
    pairs.sort_unstable();
    Some(pairs)
}

/// The orders [`staff`] takes the teams in.
fn orders(teams: usize) -> Vec<Vec<usize>> {
    if teams > 4 {
        return (0..teams)
            .map(|r| (0..teams).map(|t| (t + r) % teams).collect())
            .collect();
    }
    let mut out = Vec::new();
    let mut order: Vec<usize> = (0..teams).collect();
    permute(&mut order, 0, &mut out);
    out
}

fn permute(order: &mut Vec<usize>, from: usize, out: &mut Vec<Vec<usize>>) {
    if from == order.len() {
        out.push(order.clone());
        return;
    }
    for i in from..order.len() {
        order.swap(from, i);
        permute(order, from + 1, out);
        order.swap(from, i);
    }
}
