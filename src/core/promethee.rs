//! PROMETHEE II ranking and the selection rule of the spec ("Selection").
//!
//! Two entry points:
//! - [`net_flows`]: the general PROMETHEE II on a decision matrix (rows are
//!   alternatives, columns criteria) with per-criterion weight, direction and
//!   preference function. O(n^2 * k).
//! - [`net_flows_range_vshape`]: the spec's form on objective vectors
//!   ([`Point`], all minimized) with the V-shape preference whose threshold is the
//!   criterion's range over the alternatives. O(n), by a closed form (see there).
//!
//! [`select`] applies the spec's selection rule on top of the latter.
//!
//! Definitions (for alternatives `a`, `b`, criterion `c` with normalized weight
//! `w_c` and preference function `P_c`):
//! - `d_c(a, b)` = how much better `a` is than `b` on `c` (`x_b - x_a` when
//!   minimized, `x_a - x_b` when maximized);
//! - `pi(a, b) = sum_c w_c * P_c(d_c(a, b))`;
//! - `phi(a) = 1/(n-1) * sum_{b != a} (pi(a, b) - pi(b, a))`; one alternative has
//!   `phi = 0`.

use std::cmp::Ordering;

use super::pareto::Point;

/// Net flows within this distance of the best one are tied in [`select`].
pub const FLOW_TIE_TOL: f64 = 1e-9;

/// Whether a criterion is better low or high.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum Direction {
    /// Lower values are better.
    Minimize,
    /// Higher values are better.
    Maximize,
}

/// The preference function `P(d)` of a criterion, `d` being how much better one
/// alternative is than the other (negative when worse).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub enum Preference {
    /// Usual criterion: `P(d) = 1` if `d > 0`, else 0.
    Usual,
    /// V-shape (linear) with threshold `p >= 0`: `P(d) = min(1, max(0, d) / p)`;
    /// `p = 0` behaves as [`Preference::Usual`].
    VShape {
        /// The preference threshold (difference at which preference becomes full).
        p: f64,
    },
    /// V-shape whose threshold is the criterion's range (max - min) over the
    /// alternatives; `P = 0` everywhere when that range is 0.
    VShapeRange,
}

/// One criterion of a decision matrix.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Criterion {
    /// Non-negative weight; the weights of all criteria are normalized to sum 1.
    pub weight: f64,
    /// Whether the criterion is minimized or maximized.
    pub direction: Direction,
    /// The preference function.
    pub preference: Preference,
}

/// Why PROMETHEE II could not be computed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PrometheeError {
    /// A weight is negative or not finite.
    #[error("weight {index} is {value}: weights must be finite and non-negative")]
    InvalidWeight {
        /// Index of the offending criterion.
        index: usize,
        /// Its weight.
        value: f64,
    },
    /// All weights are zero (or there are no criteria), so they cannot be normalized.
    #[error("weights sum to zero: at least one weight must be positive")]
    ZeroWeights,
    /// A row of the matrix does not have one value per criterion.
    #[error("alternative {row} has {found} values, expected {expected} (one per criterion)")]
    RowLength {
        /// Index of the offending alternative.
        row: usize,
        /// Number of criteria.
        expected: usize,
        /// Number of values in the row.
        found: usize,
    },
    /// A value of the matrix is NaN or infinite.
    #[error("value of alternative {row}, criterion {criterion} is not finite")]
    NonFiniteValue {
        /// Index of the alternative.
        row: usize,
        /// Index of the criterion.
        criterion: usize,
    },
    /// A V-shape threshold is negative or not finite.
    #[error("criterion {criterion} has V-shape threshold {p}: must be finite and >= 0")]
    InvalidThreshold {
        /// Index of the criterion.
        criterion: usize,
        /// The threshold.
        p: f64,
    },
    /// The id lists given to [`select`] are not one per alternative.
    #[error("{ids} id lists for {points} alternatives")]
    IdsLength {
        /// Number of alternatives.
        points: usize,
        /// Number of id lists.
        ids: usize,
    },
}

/// Normalizes weights to sum 1.
///
/// Errors: [`PrometheeError::InvalidWeight`] if any weight is negative or not
/// finite, [`PrometheeError::ZeroWeights`] if they are all zero or the slice is
/// empty.
pub fn normalize_weights(weights: &[f64]) -> Result<Vec<f64>, PrometheeError> {
    for (index, &value) in weights.iter().enumerate() {
        if !value.is_finite() || value < 0.0 {
            return Err(PrometheeError::InvalidWeight { index, value });
        }
    }
    let sum: f64 = weights.iter().sum();
    if sum <= 0.0 || !sum.is_finite() {
        return Err(PrometheeError::ZeroWeights);
    }
    Ok(weights.iter().map(|w| w / sum).collect())
}

/// Evaluates a preference function at difference `d`, with `range` the criterion's
/// range over the alternatives (used by [`Preference::VShapeRange`]).
fn preference_value(pref: Preference, d: f64, range: f64) -> f64 {
    if d <= 0.0 {
        return 0.0;
    }
    let p = match pref {
        Preference::Usual => return 1.0,
        Preference::VShape { p } => p,
        Preference::VShapeRange => {
            if range <= 0.0 {
                return 0.0;
            }
            range
        }
    };
    if p <= 0.0 {
        1.0
    } else {
        (d / p).min(1.0)
    }
}

/// PROMETHEE II net flows of the alternatives (rows of `matrix`) under `criteria`
/// (one value per criterion in every row). Weights are normalized to sum 1 (see
/// [`normalize_weights`]). Zero alternatives give `[]`, one gives `[0.0]`.
///
/// Computes `phi(a) = 1/(n-1) * sum_b (pi(a,b) - pi(b,a))` pairwise, O(n^2 * k).
pub fn net_flows<R: AsRef<[f64]>>(
    matrix: &[R],
    criteria: &[Criterion],
) -> Result<Vec<f64>, PrometheeError> {
    let weights: Vec<f64> = criteria.iter().map(|c| c.weight).collect();
    let weights = normalize_weights(&weights)?;
    check_matrix(matrix, criteria)?;
    let k = criteria.len();
    let n = matrix.len();
    if n <= 1 {
        return Ok(vec![0.0; n]);
    }
    let ranges: Vec<f64> = (0..k)
        .map(|c| {
            let (lo, hi) = matrix
                .iter()
                .map(|r| r.as_ref()[c])
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
                    (lo.min(v), hi.max(v))
                });
            hi - lo
        })
        .collect();
    // pi(a, b) for the ordered pair.
    let pi = |a: &[f64], b: &[f64]| -> f64 {
        criteria
            .iter()
            .enumerate()
            .map(|(c, crit)| {
                let d = match crit.direction {
                    Direction::Minimize => b[c] - a[c],
                    Direction::Maximize => a[c] - b[c],
                };
                weights[c] * preference_value(crit.preference, d, ranges[c])
            })
            .sum()
    };
    let scale = 1.0 / (n as f64 - 1.0);
    Ok(matrix
        .iter()
        .enumerate()
        .map(|(i, a)| {
            let a = a.as_ref();
            let sum: f64 = matrix
                .iter()
                .enumerate()
                .filter(|&(j, _)| j != i)
                .map(|(_, b)| {
                    let b = b.as_ref();
                    pi(a, b) - pi(b, a)
                })
                .sum();
            sum * scale
        })
        .collect())
}

/// Validates the thresholds of `criteria` and the rows of `matrix` (one finite
/// value per criterion).
fn check_matrix<R: AsRef<[f64]>>(
    matrix: &[R],
    criteria: &[Criterion],
) -> Result<(), PrometheeError> {
    let k = criteria.len();
    for (criterion, c) in criteria.iter().enumerate() {
        if let Preference::VShape { p } = c.preference {
            if !p.is_finite() || p < 0.0 {
                return Err(PrometheeError::InvalidThreshold { criterion, p });
            }
        }
    }
    for (row, r) in matrix.iter().enumerate() {
        let r = r.as_ref();
        if r.len() != k {
            return Err(PrometheeError::RowLength {
                row,
                expected: k,
                found: r.len(),
            });
        }
        if let Some(criterion) = r.iter().position(|v| !v.is_finite()) {
            return Err(PrometheeError::NonFiniteValue { row, criterion });
        }
    }
    Ok(())
}

/// Validates the points of [`net_flows_range_vshape`] and [`select`].
fn check_points(points: &[Point]) -> Result<(), PrometheeError> {
    for (row, p) in points.iter().enumerate() {
        if let Some(criterion) = p.iter().position(|v| !v.is_finite()) {
            return Err(PrometheeError::NonFiniteValue { row, criterion });
        }
    }
    Ok(())
}

/// The spec's PROMETHEE II on objective vectors `[time, cost, robots]` (all
/// minimized), V-shape preference with threshold `p_c` = the criterion's range
/// `R_c` over the alternatives (`P = 0` when `R_c = 0`), `weights` normalized to
/// sum 1 (errors as in [`normalize_weights`]; non-finite points give
/// [`PrometheeError::NonFiniteValue`]). O(n) instead of O(n^2).
///
/// Derivation: for two alternatives, `|x_a - x_b| <= R_c`, so the V-shape never
/// saturates and `P(d) = max(0, d) / R_c`. With `d = x_b - x_a`,
/// `P(d) - P(-d) = (max(0, d) - max(0, -d)) / R_c = d / R_c`, i.e.
/// `pi_c(a,b) - pi_c(b,a) = (x_b - x_a) / R_c`, linear in the values. Summing over
/// all `b` (the `b = a` term is 0): `sum_b (x_b - x_a) / R_c = n (mean_c - x_a) / R_c`,
/// hence
/// `phi(a) = n/(n-1) * sum_c w_c (mean_c - x_a) / R_c`, criteria with `R_c = 0`
/// contributing 0. Zero points give `[]`, one gives `[0.0]`.
pub fn net_flows_range_vshape(
    points: &[Point],
    weights: [f64; 3],
) -> Result<Vec<f64>, PrometheeError> {
    let w = normalize_weights(&weights)?;
    check_points(points)?;
    let n = points.len();
    if n <= 1 {
        return Ok(vec![0.0; n]);
    }
    let nf = n as f64;
    let mut mean = [0.0; 3];
    let mut lo = [f64::INFINITY; 3];
    let mut hi = [f64::NEG_INFINITY; 3];
    for p in points {
        for c in 0..3 {
            mean[c] += p[c];
            lo[c] = lo[c].min(p[c]);
            hi[c] = hi[c].max(p[c]);
        }
    }
    // Per-criterion coefficient w_c / R_c (0 for a constant criterion).
    let mut coef = [0.0; 3];
    for c in 0..3 {
        mean[c] /= nf;
        let range = hi[c] - lo[c];
        if range > 0.0 {
            coef[c] = w[c] / range;
        }
    }
    let scale = nf / (nf - 1.0);
    Ok(points
        .iter()
        .map(|p| scale * (0..3).map(|c| coef[c] * (mean[c] - p[c])).sum::<f64>())
        .collect())
}

/// The spec's selection: index of the alternative with the highest net flow of
/// [`net_flows_range_vshape`]; every alternative whose net flow is within
/// [`FLOW_TIE_TOL`] of the highest is tied, and ties go to lower time, then lower
/// cost, then fewer robots, then the lexicographically smallest sorted id list
/// (ids compared as strings; each list is sorted here, so the caller may pass it
/// in any order). `ids[i]` are the member ids of alternative `i`.
///
/// `Ok(None)` when there are no alternatives; one alternative is selected.
/// Errors: invalid weights or non-finite points (as in
/// [`net_flows_range_vshape`]), or [`PrometheeError::IdsLength`] when `ids` is not
/// one list per point.
pub fn select<S: AsRef<[String]>>(
    points: &[Point],
    ids: &[S],
    weights: [f64; 3],
) -> Result<Option<usize>, PrometheeError> {
    if ids.len() != points.len() {
        return Err(PrometheeError::IdsLength {
            points: points.len(),
            ids: ids.len(),
        });
    }
    let flows = net_flows_range_vshape(points, weights)?;
    let best = flows.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let sorted_ids = |i: usize| -> Vec<&str> {
        let mut v: Vec<&str> = ids[i].as_ref().iter().map(String::as_str).collect();
        v.sort_unstable();
        v
    };
    let tie_break = |a: usize, b: usize| -> Ordering {
        let (pa, pb) = (&points[a], &points[b]);
        pa[0]
            .total_cmp(&pb[0])
            .then(pa[1].total_cmp(&pb[1]))
            .then(pa[2].total_cmp(&pb[2]))
            .then_with(|| sorted_ids(a).cmp(&sorted_ids(b)))
    };
    Ok((0..points.len())
        .filter(|&i| flows[i] >= best - FLOW_TIE_TOL)
        .min_by(|&a, &b| tie_break(a, b)))
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn crit(weight: f64, direction: Direction, preference: Preference) -> Criterion {
        Criterion {
            weight,
            direction,
            preference,
        }
    }

    fn assert_close(a: &[f64], b: &[f64], tol: f64) {
        assert_eq!(a.len(), b.len(), "{a:?} vs {b:?}");
        for (x, y) in a.iter().zip(b) {
            assert!((x - y).abs() <= tol, "{a:?} vs {b:?}");
        }
    }

    fn ids(lists: &[&[&str]]) -> Vec<Vec<String>> {
        lists
            .iter()
            .map(|l| l.iter().map(|s| s.to_string()).collect())
            .collect()
    }

    /// pymcdm's documented PROMETHEE II example (usual preference, benefit criteria).
    #[test]
    fn pymcdm_example() {
        let m = [[4.0, 3.0, 2.0], [3.0, 2.0, 4.0], [5.0, 1.0, 3.0]];
        let cs: Vec<Criterion> = [0.5, 0.3, 0.2]
            .iter()
            .map(|&w| crit(w, Direction::Maximize, Preference::Usual))
            .collect();
        let f = net_flows(&m, &cs).unwrap();
        assert_close(&f, &[0.1, -0.3, 0.2], 1e-12);
        // Same matrix as Vec rows, weights scaled by 10: same flows.
        let rows: Vec<Vec<f64>> = m.iter().map(|r| r.to_vec()).collect();
        let cs10: Vec<Criterion> = cs
            .iter()
            .map(|c| Criterion {
                weight: c.weight * 10.0,
                ..*c
            })
            .collect();
        assert_close(&net_flows(&rows, &cs10).unwrap(), &[0.1, -0.3, 0.2], 1e-12);
    }

    /// Hand-worked V-shape example, 3 alternatives, minimized.
    /// Time: [1, 3, 5] (range 4), cost: [10, 0, 10] (range 10), robots: [2, 2, 2].
    /// Weights (time .5, cost .5, robots 0).
    /// Time diffs: pi_t(a,b)-pi_t(b,a) = (x_b - x_a)/4:
    ///   A: (2 + 4)/4 = 1.5; B: (-2 + 2)/4 = 0; C: (-4 - 2)/4 = -1.5.
    /// Cost: A: (-10 + 0)/10 = -1; B: (10 + 10)/10 = 2; C: (0 - 10)/10 = -1.
    /// phi = 1/2 * (0.5 * time + 0.5 * cost): A 0.125, B 0.5, C -0.625.
    #[test]
    fn hand_worked_vshape_range() {
        let pts = [[1.0, 10.0, 2.0], [3.0, 0.0, 2.0], [5.0, 10.0, 2.0]];
        let expected = [0.125, 0.5, -0.625];
        let f = net_flows_range_vshape(&pts, [0.5, 0.5, 0.0]).unwrap();
        assert_close(&f, &expected, 1e-12);
        let cs = [
            crit(0.5, Direction::Minimize, Preference::VShapeRange),
            crit(0.5, Direction::Minimize, Preference::VShapeRange),
            crit(0.0, Direction::Minimize, Preference::VShapeRange),
        ];
        assert_close(&net_flows(&pts, &cs).unwrap(), &expected, 1e-12);
        // Explicit thresholds equal to the ranges give the same.
        let cs = [
            crit(0.5, Direction::Minimize, Preference::VShape { p: 4.0 }),
            crit(0.5, Direction::Minimize, Preference::VShape { p: 10.0 }),
            crit(0.0, Direction::Minimize, Preference::VShape { p: 1.0 }),
        ];
        assert_close(&net_flows(&pts, &cs).unwrap(), &expected, 1e-12);
        let ids = ids(&[&["a"], &["b"], &["c"]]);
        assert_eq!(select(&pts, &ids, [0.5, 0.5, 0.0]).unwrap(), Some(1));
        // Time only: A.
        assert_eq!(select(&pts, &ids, [1.0, 0.0, 0.0]).unwrap(), Some(0));
    }

    #[test]
    fn vshape_saturates_beyond_threshold() {
        // p = 1 on differences of 2 saturates: same as usual.
        let m = [[0.0], [2.0]];
        let f = net_flows(
            &m,
            &[crit(
                1.0,
                Direction::Minimize,
                Preference::VShape { p: 1.0 },
            )],
        )
        .unwrap();
        assert_close(&f, &[1.0, -1.0], 1e-12);
        let f = net_flows(
            &m,
            &[crit(
                1.0,
                Direction::Minimize,
                Preference::VShape { p: 4.0 },
            )],
        )
        .unwrap();
        assert_close(&f, &[0.5, -0.5], 1e-12);
        let f = net_flows(
            &m,
            &[crit(
                1.0,
                Direction::Minimize,
                Preference::VShape { p: 0.0 },
            )],
        )
        .unwrap();
        assert_close(&f, &[1.0, -1.0], 1e-12);
    }

    #[test]
    fn weight_normalization() {
        assert_eq!(
            normalize_weights(&[2.0, 1.0, 1.0]).unwrap(),
            vec![0.5, 0.25, 0.25]
        );
        assert_eq!(
            normalize_weights(&[0.0, 0.0]),
            Err(PrometheeError::ZeroWeights)
        );
        assert_eq!(normalize_weights(&[]), Err(PrometheeError::ZeroWeights));
        assert!(matches!(
            normalize_weights(&[1.0, -1.0]),
            Err(PrometheeError::InvalidWeight { index: 1, .. })
        ));
        assert!(matches!(
            normalize_weights(&[f64::NAN, 1.0]),
            Err(PrometheeError::InvalidWeight { index: 0, .. })
        ));
        assert!(matches!(
            normalize_weights(&[f64::INFINITY]),
            Err(PrometheeError::InvalidWeight { index: 0, .. })
        ));
        // Scaled weights give the same flows.
        let pts = [[1.0, 10.0, 2.0], [3.0, 0.0, 2.0], [5.0, 10.0, 4.0]];
        let a = net_flows_range_vshape(&pts, [1.0, 2.0, 3.0]).unwrap();
        let b = net_flows_range_vshape(&pts, [10.0, 20.0, 30.0]).unwrap();
        assert_close(&a, &b, 1e-12);
        assert_eq!(
            net_flows_range_vshape(&pts, [0.0, 0.0, 0.0]),
            Err(PrometheeError::ZeroWeights)
        );
    }

    #[test]
    fn input_errors() {
        let cs = [crit(1.0, Direction::Minimize, Preference::Usual)];
        assert!(matches!(
            net_flows(&[vec![1.0], vec![1.0, 2.0]], &cs),
            Err(PrometheeError::RowLength {
                row: 1,
                expected: 1,
                found: 2
            })
        ));
        assert!(matches!(
            net_flows(&[[f64::NAN]], &cs),
            Err(PrometheeError::NonFiniteValue {
                row: 0,
                criterion: 0
            })
        ));
        let bad = [crit(
            1.0,
            Direction::Minimize,
            Preference::VShape { p: -1.0 },
        )];
        assert!(matches!(
            net_flows(&[[1.0]], &bad),
            Err(PrometheeError::InvalidThreshold { criterion: 0, .. })
        ));
        assert!(matches!(
            net_flows_range_vshape(&[[1.0, f64::INFINITY, 0.0]], [1.0, 0.0, 0.0]),
            Err(PrometheeError::NonFiniteValue {
                row: 0,
                criterion: 1
            })
        ));
        let pts = [[1.0, 1.0, 1.0]];
        assert_eq!(
            select::<Vec<String>>(&pts, &[], [1.0, 0.0, 0.0]),
            Err(PrometheeError::IdsLength { points: 1, ids: 0 })
        );
    }

    #[test]
    fn zero_and_one_alternative() {
        let cs = [crit(1.0, Direction::Minimize, Preference::Usual)];
        assert_eq!(net_flows::<[f64; 1]>(&[], &cs).unwrap(), Vec::<f64>::new());
        assert_eq!(net_flows(&[[3.0]], &cs).unwrap(), vec![0.0]);
        assert_eq!(
            net_flows_range_vshape(&[[1.0, 2.0, 3.0]], [1.0, 0.0, 0.0]).unwrap(),
            vec![0.0]
        );
        let none: [Vec<String>; 0] = [];
        assert_eq!(select(&[], &none, [1.0, 0.0, 0.0]).unwrap(), None);
        assert_eq!(
            select(&[[9.0, 9.0, 9.0]], &ids(&[&["x"]]), [1.0, 0.0, 0.0]).unwrap(),
            Some(0)
        );
    }

    #[test]
    fn constant_criterion_has_no_preference() {
        let pts = [[2.0, 1.0, 3.0], [2.0, 1.0, 3.0]];
        assert_eq!(
            net_flows_range_vshape(&pts, [1.0, 1.0, 1.0]).unwrap(),
            vec![0.0, 0.0]
        );
    }

    #[test]
    fn tie_goes_to_lower_time() {
        // Cost only weighted, equal cost: all flows 0; lower time wins.
        let pts = [[5.0, 1.0, 1.0], [3.0, 1.0, 9.0], [4.0, 1.0, 1.0]];
        let ids = ids(&[&["a"], &["b"], &["c"]]);
        assert_eq!(select(&pts, &ids, [0.0, 1.0, 0.0]).unwrap(), Some(1));
    }

    #[test]
    fn tie_goes_to_lower_cost() {
        let pts = [[3.0, 2.0, 1.0], [3.0, 1.0, 5.0], [3.0, 3.0, 1.0]];
        let ids = ids(&[&["a"], &["b"], &["c"]]);
        // Time only: all equal, tie -> lower cost.
        assert_eq!(select(&pts, &ids, [1.0, 0.0, 0.0]).unwrap(), Some(1));
    }

    #[test]
    fn tie_goes_to_fewer_robots() {
        let pts = [[3.0, 2.0, 4.0], [3.0, 2.0, 2.0], [3.0, 2.0, 3.0]];
        let ids = ids(&[&["a"], &["b"], &["c"]]);
        assert_eq!(select(&pts, &ids, [1.0, 1.0, 0.0]).unwrap(), Some(1));
    }

    #[test]
    fn tie_goes_to_smallest_sorted_ids() {
        let pts = [[1.0, 1.0, 2.0], [1.0, 1.0, 2.0], [1.0, 1.0, 2.0]];
        // Sorted lists: ["r2","r3"], ["r1","r9"], ["r1","r10"]; "r10" < "r9" as
        // strings, so the third is smallest.
        let l = ids(&[&["r3", "r2"], &["r9", "r1"], &["r10", "r1"]]);
        assert_eq!(select(&pts, &l, [1.0, 0.0, 0.0]).unwrap(), Some(2));
        // A proper prefix is smaller: ["r1"] < ["r1", "r2"].
        let l = ids(&[&["r2", "r1"], &["r1"], &["r2"]]);
        assert_eq!(select(&pts, &l, [1.0, 0.0, 0.0]).unwrap(), Some(1));
        // Works with slices of slices too.
        let owned = ids(&[&["b"], &["a"], &["c"]]);
        let slices: Vec<&[String]> = owned.iter().map(|v| v.as_slice()).collect();
        assert_eq!(select(&pts, &slices, [1.0, 0.0, 0.0]).unwrap(), Some(1));
    }

    #[test]
    fn flows_decide_before_tie_rules() {
        // Flows clearly apart: the higher flow wins even with a higher time.
        let pts = [[2.0, 0.0, 1.0], [1.0, 5.0, 1.0]];
        let l = ids(&[&["a"], &["b"]]);
        assert_eq!(select(&pts, &l, [1.0, 2.0, 0.0]).unwrap(), Some(0));
        // Mirror-image values, equal weights: flows exactly 0; lower time wins.
        let pts = [[2.0, 1.0, 1.0], [1.0, 2.0, 1.0]];
        assert_eq!(select(&pts, &l, [1.0, 1.0, 0.0]).unwrap(), Some(1));
    }

    #[test]
    fn near_ties_within_tolerance() {
        // Time and cost parts cancel up to rounding noise (0.1, 0.2, 0.3 are not
        // exact in binary): flows are within 1e-9 of each other and the tie rule
        // (lower time) decides.
        let pts = [[0.1, 0.3, 1.0], [0.3, 0.1, 1.0], [0.2, 0.2, 1.0]];
        let l = ids(&[&["b"], &["a"], &["c"]]);
        let f = net_flows_range_vshape(&pts, [1.0, 1.0, 0.0]).unwrap();
        assert!(f.iter().all(|x| x.abs() < 1e-9), "{f:?}");
        assert_eq!(select(&pts, &l, [1.0, 1.0, 0.0]).unwrap(), Some(0));
        // Two alternatives, phi_A = w_t - w_c (normalized): a cost weight larger by
        // 1e-6 gives B a lead of ~5e-7, not a tie, so B wins despite higher time;
        // larger by 1e-12 is a tie and A (lower time) wins.
        let pts = [[1.0, 2.0, 1.0], [2.0, 1.0, 1.0]];
        let l = ids(&[&["a"], &["b"]]);
        assert_eq!(select(&pts, &l, [1.0, 1.0 + 1e-6, 0.0]).unwrap(), Some(1));
        assert_eq!(select(&pts, &l, [1.0, 1.0 + 1e-12, 0.0]).unwrap(), Some(0));
    }

    fn pairwise_spec(points: &[Point], weights: [f64; 3]) -> Vec<f64> {
        let cs: Vec<Criterion> = weights
            .iter()
            .map(|&w| crit(w, Direction::Minimize, Preference::VShapeRange))
            .collect();
        net_flows(points, &cs).unwrap()
    }

    fn arb_point() -> impl Strategy<Value = Point> {
        prop_oneof![
            // Small integer grid: many equal values and constant criteria.
            (0u8..4, 0u8..4, 1u8..4).prop_map(|(a, b, c)| [a as f64, b as f64, c as f64]),
            (0.0..1000.0f64, 0.0..100.0f64, 1.0..20.0f64).prop_map(|(a, b, c)| [a, b, c.round()]),
        ]
    }

    proptest! {
        #[test]
        fn closed_form_equals_pairwise(
            pts in prop::collection::vec(arb_point(), 0..25),
            w in (0.0..1.0f64, 0.0..1.0f64, 0.0..1.0f64),
        ) {
            let weights = [w.0, w.1, w.2 + 1e-3];
            let fast = net_flows_range_vshape(&pts, weights).unwrap();
            let slow = pairwise_spec(&pts, weights);
            prop_assert_eq!(fast.len(), slow.len());
            for (a, b) in fast.iter().zip(&slow) {
                prop_assert!((a - b).abs() <= 1e-9, "{} vs {}", a, b);
            }
            // Net flows sum to 0.
            prop_assert!(fast.iter().sum::<f64>().abs() <= 1e-9);
        }

        #[test]
        fn selected_has_max_flow_and_is_nondominated(
            pts in prop::collection::vec(arb_point(), 1..20),
        ) {
            let l: Vec<Vec<String>> = (0..pts.len()).map(|i| vec![format!("r{i}")]).collect();
            let s = select(&pts, &l, [1.0, 1.0, 1.0]).unwrap();
            let s = s.unwrap();
            let f = net_flows_range_vshape(&pts, [1.0, 1.0, 1.0]).unwrap();
            let best = f.iter().copied().fold(f64::NEG_INFINITY, f64::max);
            prop_assert!(f[s] >= best - FLOW_TIE_TOL);
            // With all weights positive, nothing dominates the selected point.
            prop_assert!(!pts.iter().any(|q| crate::core::pareto::dominates(q, &pts[s])));
        }
    }
}
