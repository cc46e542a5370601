//! The `different` constraint's split check: can the members carrying both kinds
//! be divided between the sensing side and the actuating side ([`can_split`])?

/// Tolerance of "the coalition's sum is >= the requirement".
pub const CAP_TOL: f64 = 1e-9;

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
    let (greedy, frac) = bounds(both, cap);
    if greedy >= need_s {
        return true;
    }
    if frac < need_s {
        return false;
    }
    if both.iter().all(|b| b.1.fract() == 0.0) && cap < 1e5 {
        return knapsack(both, cap) >= need_s;
    }
    branch_and_bound(both, 0, cap, 0.0, need_s)
}

/// A lower bound (greedy with skipping: every item that still fits) and an upper
/// bound (Dantzig's fractional one) of the knapsack's optimum over `both`, sorted
/// by density, with capacity `cap`: `(greedy, fractional)`.
fn bounds(both: &[(f64, f64)], cap: f64) -> (f64, f64) {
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
    (greedy, frac)
}

/// The knapsack's optimum over `both` (integer weights) with capacity `cap`, by
/// dynamic programming over the capacity.
fn knapsack(both: &[(f64, f64)], cap: f64) -> f64 {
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
    best[c]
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
