//! The paper side by side: each of its claims, the paper's numbers, ours, and a
//! verdict computed by a fixed rule (stated in the claim), separately for the
//! `scaled` and the `paper` profile (each QMOPSO compared with the baselines that
//! use the same initialization).
//!
//! Timing claims (Figs. 2-4) are judged against the run-to-run noise: every
//! timing case runs several times on the same scenario and seed
//! ([`super::plan::Plan::timing_repeats`]), each configuration once per repeat
//! cycle, every algorithm on one thread. Two times are compared run by run: one
//! is called lower than the other only when the median ratio of the paired runs
//! is beyond [`MARGIN`] and at least [`AGREE`] of the pairs agree on the order;
//! otherwise the verdict is "within noise". The numbers are shown as
//! `median [min, max]` over all runs.
//!
//! An earlier rule (medians apart by more than the larger range, max - min, on
//! every seed) let one slow run decide and flipped 4 of 24 verdicts between two
//! runs at the same commit; so did timing QMOPSO on both cores against one-thread
//! baselines, which made its times depend on what else held the second core.
use std::collections::BTreeMap;

use super::experiments::scaling_configs;
use super::plan::Config;
use super::raw::{RawData, RunRecord};
use super::stats::{cell, median, num, Format};
use super::tables::{
    coverage_values, large_sizes, metric_values, share, Table, RATIO, SECONDS, SPACING,
};
use crate::core::solve::{Algorithm, Profile};

/// Share below which a time is called negligible.
pub const NEGLIGIBLE: f64 = 0.05;

fn med(values: &[Option<f64>]) -> Option<f64> {
    let v: Vec<f64> = values.iter().flatten().copied().collect();
    median(&v)
}

fn show(x: Option<f64>, f: Format) -> String {
    x.map_or_else(|| "n/a".into(), |v| num(v, f))
}

/// Median of a metric of one configuration in one experiment and size.
pub fn metric_median(
    raw: &RawData,
    experiment: &str,
    reference: &str,
    robots: usize,
    config: &str,
    field: fn(&super::raw::MetricRecord) -> Option<f64>,
) -> Option<f64> {
    med(&metric_values(
        raw,
        |m| {
            m.experiment == experiment
                && m.reference == reference
                && m.robots == robots
                && m.config == config
        },
        field,
    ))
}

/// The outcome of one case of a claim.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Tri {
    /// The claim holds.
    Yes,
    /// It does not.
    No,
    /// Neither side is better (equal values).
    Tie,
    /// The difference is not larger than the measured run-to-run spread.
    Noise,
}

fn tri(yes: bool, tie: bool) -> Tri {
    if yes {
        Tri::Yes
    } else if tie {
        Tri::Tie
    } else {
        Tri::No
    }
}

/// Verdict over several cases (sizes, populations): `holds`, `does not hold`,
/// `does not hold (tie)`, or which cases hold, which do not and which tie; cases
/// without data are named.
fn verdict(cases: &[(String, Option<Tri>)]) -> String {
    let pick = |t: Option<Tri>| -> Vec<&str> {
        cases
            .iter()
            .filter(|c| c.1 == t)
            .map(|c| c.0.as_str())
            .collect()
    };
    let (yes, no, tie, noise, none) = (
        pick(Some(Tri::Yes)),
        pick(Some(Tri::No)),
        pick(Some(Tri::Tie)),
        pick(Some(Tri::Noise)),
        pick(None),
    );
    let defined = yes.len() + no.len() + tie.len() + noise.len();
    let mut v = if defined == 0 {
        "undefined (no data)".to_string()
    } else if yes.len() == defined {
        "holds".to_string()
    } else if no.len() == defined {
        "does not hold".to_string()
    } else if tie.len() == defined {
        "does not hold (tie)".to_string()
    } else if noise.len() == defined {
        "within noise".to_string()
    } else {
        let mut parts = Vec::new();
        if !yes.is_empty() {
            parts.push(format!("holds at {}", yes.join(", ")));
        }
        if !no.is_empty() {
            parts.push(format!("does not hold at {}", no.join(", ")));
        }
        if !tie.is_empty() {
            parts.push(format!("tie at {}", tie.join(", ")));
        }
        if !noise.is_empty() {
            parts.push(format!("within noise at {}", noise.join(", ")));
        }
        parts.join("; ")
    };
    if !none.is_empty() && defined > 0 {
        v.push_str(&format!("; undefined at {}", none.join(", ")));
    }
    v
}

/// `a` is strictly the lowest of the three (tie: it shares the lowest value).
fn lowest(a: Option<f64>, b: Option<f64>, c: Option<f64>) -> Option<Tri> {
    let (a, b, c) = (a?, b?, c?);
    Some(tri(a < b && a < c, a <= b.min(c)))
}

/// `a` is strictly the highest of the three (tie: it shares the highest value).
fn highest(a: Option<f64>, b: Option<f64>, c: Option<f64>) -> Option<Tri> {
    lowest(a.map(|x| -x), b.map(|x| -x), c.map(|x| -x))
}

/// The runs of one timing case, by scenario seed.
type BySeed = BTreeMap<u64, Vec<f64>>;

fn by_seed(
    raw: &RawData,
    keep: impl Fn(&RunRecord) -> bool,
    field: impl Fn(&RunRecord) -> Option<f64>,
) -> BySeed {
    let mut out = BySeed::new();
    for r in raw.runs.iter().filter(|r| keep(r)) {
        if let Some(v) = field(r) {
            out.entry(r.seed).or_default().push(v);
        }
    }
    out
}

fn range(v: &[f64]) -> (f64, f64) {
    v.iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &x| {
            (lo.min(x), hi.max(x))
        })
}

/// Median ratio `b / a` beyond which (or below whose inverse) two times can be
/// called different. Two quick evaluations at the same commit on this 2-core
/// machine moved one configuration's median time by 5-9% (so a ratio of two
/// medians by up to about 15%); a smaller difference is not a finding.
pub const MARGIN: f64 = 0.15;

/// Share of the paired runs that must agree on the order for a verdict.
pub const AGREE: f64 = 0.8;

/// The paired runs of `a` and `b`: the k-th run of each seed both have. The
/// timing experiments run every configuration once per repeat cycle, so a pair
/// was measured minutes apart at most and a slow change of the machine's speed
/// hits both of its sides alike.
fn pairs(a: &BySeed, b: &BySeed) -> Vec<(f64, f64)> {
    a.iter()
        .filter_map(|(seed, x)| b.get(seed).map(|y| (x, y)))
        .flat_map(|(x, y)| x.iter().copied().zip(y.iter().copied()))
        .collect()
}

/// `a` is below `b` beyond the run-to-run noise, judged on the paired runs
/// ([`pairs`]): `Yes` when the median of the ratios `b / a` is above
/// `1 + MARGIN` and at least `AGREE` of the pairs have `a` below `b`; `No` the
/// other way round; `Tie` when every pair holds equal values; anything else is
/// `Noise`. A single slow run (another job on the machine) moves a median of
/// ratios little and a pair count by one, so the verdict does not hang on it.
fn separated_below(a: &BySeed, b: &BySeed) -> Option<Tri> {
    let p = pairs(a, b);
    if p.is_empty() {
        return None;
    }
    if p.iter().all(|(x, y)| x == y) {
        return Some(Tri::Tie);
    }
    let ratios: Vec<f64> = p
        .iter()
        .map(|&(x, y)| match (x > 0.0, y > 0.0) {
            (true, _) => y / x,
            (false, true) => f64::INFINITY,
            (false, false) => 1.0,
        })
        .collect();
    let mid = median(&ratios).unwrap_or(1.0);
    let need = (AGREE * p.len() as f64).ceil() as usize;
    let below = p.iter().filter(|(x, y)| x < y).count();
    let above = p.iter().filter(|(x, y)| x > y).count();
    Some(if mid > 1.0 + MARGIN && below >= need {
        Tri::Yes
    } else if mid < 1.0 / (1.0 + MARGIN) && above >= need {
        Tri::No
    } else {
        Tri::Noise
    })
}

/// `a` is below both `b` and `c` beyond the spread (`No` as soon as one of them
/// is below `a` beyond it).
fn lowest_runs(a: &BySeed, b: &BySeed, c: &BySeed) -> Option<Tri> {
    let (ab, ac) = (separated_below(a, b)?, separated_below(a, c)?);
    Some(match (ab, ac) {
        (Tri::Yes, Tri::Yes) => Tri::Yes,
        (Tri::No, _) | (_, Tri::No) => Tri::No,
        (Tri::Tie, Tri::Tie) => Tri::Tie,
        _ => Tri::Noise,
    })
}

/// Every run's value below `limit` (`Yes`), every one at or above it (`No`), or
/// the runs on both sides of it (`Noise`).
fn runs_below(runs: &BySeed, limit: f64) -> Option<Tri> {
    let all: Vec<f64> = runs.values().flatten().copied().collect();
    if all.is_empty() {
        return None;
    }
    let (lo, hi) = range(&all);
    Some(if hi < limit {
        Tri::Yes
    } else if lo >= limit {
        Tri::No
    } else {
        Tri::Noise
    })
}

/// `median [min, max]` over all runs of a timing case.
fn spread(runs: &BySeed, f: Format) -> String {
    let all: Vec<Option<f64>> = runs.values().flatten().map(|&v| Some(v)).collect();
    cell(&all, f)
}

struct Trio {
    q: Config,
    n: Config,
    s: Config,
}

fn trio(profile: Profile) -> Trio {
    Trio {
        q: Config::new(Algorithm::Qmopso, profile),
        n: Config::new(Algorithm::Nsga2, profile),
        s: Config::new(Algorithm::Spea2, profile),
    }
}

fn plan_repeats(raw: &RawData) -> usize {
    raw.plan.as_ref().map_or(1, |p| p.timing_repeats.max(1))
}

/// The claims table.
pub fn table(raw: &RawData) -> Table {
    let mut t = Table {
        id: "claims".into(),
        title: format!(
            "The paper's claims against our numbers (medians over the seeds; times and time shares as median [min, max] over {} runs of each of the timing seeds, every algorithm on one thread; one time is called lower only when the median ratio of the paired runs is beyond {:.0}% and at least {:.0}% of the pairs agree: otherwise \"within noise\"; \"negligible\" means below {:.0}% of the compared time)",
            plan_repeats(raw),
            MARGIN * 100.0,
            AGREE * 100.0,
            NEGLIGIBLE * 100.0
        ),
        header: ["Claim (paper)", "Profile", "Paper's numbers", "Our numbers", "Verdict"].iter().map(|s| s.to_string()).collect(),
        rows: Vec::new(),
    };
    let Some(plan) = raw.plan.as_ref() else {
        return t;
    };
    let small = plan.small.size.robots;
    let er = |m: &super::raw::MetricRecord| m.error_ratio;
    let sp = |m: &super::raw::MetricRecord| m.spacing;
    for profile in [Profile::Scaled, Profile::Paper] {
        let tr = trio(profile);
        let p = profile.to_string();

        // Table II: NSGA-II converges better at 10 robots.
        let (eq, en) = (
            metric_median(raw, "small", "true", small, &tr.q.id, er),
            metric_median(raw, "small", "true", small, &tr.n.id, er),
        );
        let (sc_qn, sc_nq) = (
            med(&coverage_values(raw, "small", small, &tr.q.id, &tr.n.id)),
            med(&coverage_values(raw, "small", small, &tr.n.id, &tr.q.id)),
        );
        // Which side each measure favours: NSGA-II (Yes), QMOPSO (No) or neither.
        let er_side = eq.zip(en).map(|(q, n)| tri(n < q, n == q));
        let sc_side = sc_qn.zip(sc_nq).map(|(qn, nq)| tri(nq > qn, nq == qn));
        let side = |t: Tri| match t {
            Tri::Yes => "favours NSGA-II",
            Tri::No => "favours QMOPSO",
            Tri::Tie | Tri::Noise => "ties",
        };
        let v = match (er_side, sc_side) {
            (Some(Tri::Yes), Some(Tri::Yes)) => "holds".to_string(),
            (Some(Tri::No), Some(Tri::No)) => "does not hold (QMOPSO better on both)".to_string(),
            (Some(Tri::Tie), Some(Tri::Tie)) => "does not hold (tie on both)".to_string(),
            (Some(a), Some(b)) => {
                format!("partly: error ratio {}, set coverage {}", side(a), side(b))
            }
            _ => "undefined (no data)".to_string(),
        };
        t.rows.push(vec![
            format!("Table II: at {small} robots NSGA-II converges better than QMOPSO (lower error ratio, SC(NSGA-II, QMOPSO) > SC(QMOPSO, NSGA-II))"),
            p.clone(),
            "ER 0.6 (QMOPSO) vs 0.8 (NSGA-II); SC(Q,N) 0.3, SC(N,Q) 0.66".into(),
            format!(
                "ER {} vs {}; SC(Q,N) {}, SC(N,Q) {}",
                show(eq, RATIO),
                show(en, RATIO),
                show(sc_qn, Format::Fixed(2)),
                show(sc_nq, Format::Fixed(2))
            ),
            v,
        ]);

        // Table II: QMOPSO lowest spacing at 10 robots.
        let s3: Vec<Option<f64>> = [&tr.q, &tr.n, &tr.s]
            .iter()
            .map(|c| metric_median(raw, "small", "true", small, &c.id, sp))
            .collect();
        t.rows.push(vec![
            format!("Table II: at {small} robots QMOPSO has the lowest spacing (best diversity)"),
            p.clone(),
            "31.63 vs 51.45 (NSGA-II), 67.14 (SPEA-II)".into(),
            format!(
                "{} vs {}, {}",
                show(s3[0], SPACING),
                show(s3[1], SPACING),
                show(s3[2], SPACING)
            ),
            verdict(&[(format!("{small} robots"), lowest(s3[0], s3[1], s3[2]))]),
        ]);

        // Table III: lowest error ratio (union, and exact where computed).
        let large = large_sizes(raw);
        for (reference, experiment) in [("union", "quality"), ("exact", "exact")] {
            let mut cases = Vec::new();
            let mut ours = Vec::new();
            for s in &large {
                if reference == "exact"
                    && !raw
                        .exact
                        .iter()
                        .any(|e| e.robots == s.robots && e.front_size.is_some())
                {
                    continue;
                }
                let v: Vec<Option<f64>> = [&tr.q, &tr.n, &tr.s]
                    .iter()
                    .map(|c| metric_median(raw, experiment, reference, s.robots, &c.id, er))
                    .collect();
                ours.push(format!(
                    "{}: {} vs {}, {}",
                    s.robots,
                    show(v[0], RATIO),
                    show(v[1], RATIO),
                    show(v[2], RATIO)
                ));
                cases.push((format!("{} robots", s.robots), lowest(v[0], v[1], v[2])));
            }
            if cases.is_empty() {
                continue;
            }
            t.rows.push(vec![
                format!("Table III: QMOPSO has the lowest error ratio for large problems (reference: {reference})"),
                p.clone(),
                "1000: 0.23 vs 0.32, 0.30; 5000: 0.20 vs 0.31, 0.41; 10000: 0.11 vs 0.26, 0.2 (union)".into(),
                ours.join("; "),
                verdict(&cases),
            ]);
        }

        // Table III: set coverage.
        let mut cases = Vec::new();
        let mut ours = Vec::new();
        for s in &large {
            let c = |a: &Config, b: &Config| {
                med(&coverage_values(raw, "quality", s.robots, &a.id, &b.id))
            };
            let (qn, nq, qs, sq) = (
                c(&tr.q, &tr.n),
                c(&tr.n, &tr.q),
                c(&tr.q, &tr.s),
                c(&tr.s, &tr.q),
            );
            ours.push(format!(
                "{}: SC(Q,N) {} / SC(N,Q) {}, SC(Q,S) {} / SC(S,Q) {}",
                s.robots,
                show(qn, Format::Fixed(2)),
                show(nq, Format::Fixed(2)),
                show(qs, Format::Fixed(2)),
                show(sq, Format::Fixed(2))
            ));
            let ok = (|| {
                let (qn, nq, qs, sq) = (qn?, nq?, qs?, sq?);
                Some(tri(qn > nq && qs > sq, qn >= nq && qs >= sq))
            })();
            cases.push((format!("{} robots", s.robots), ok));
        }
        t.rows.push(vec![
            "Table III: QMOPSO covers NSGA-II and SPEA-II more than they cover it, at every large size".into(),
            p.clone(),
            "1000: 0.72/0, 0.8/0.1; 5000: 0.9/0.1, 1/0; 10000: 1/0, 0.93/0".into(),
            ours.join("; "),
            verdict(&cases),
        ]);

        // Table IV: spacing.
        let mut cases = Vec::new();
        let mut ours = Vec::new();
        for s in &large {
            let v: Vec<Option<f64>> = [&tr.q, &tr.n, &tr.s]
                .iter()
                .map(|c| metric_median(raw, "quality", "union", s.robots, &c.id, sp))
                .collect();
            ours.push(format!(
                "{}: {} vs {}, {}",
                s.robots,
                show(v[0], SPACING),
                show(v[1], SPACING),
                show(v[2], SPACING)
            ));
            cases.push((format!("{} robots", s.robots), lowest(v[0], v[1], v[2])));
        }
        t.rows.push(vec![
            "Table IV: QMOPSO has the lowest spacing (best diversity) at every large size".into(),
            p.clone(),
            "1000: 18.23 vs 23.11, 40.36; 5000: 16.11 vs 35.61, 37.22; 10000: 8.24 vs 19.23, 28.19"
                .into(),
            ours.join("; "),
            verdict(&cases),
        ]);

        // Fig. 1: evolves faster.
        let mut cases = Vec::new();
        let mut ours = Vec::new();
        for &it in plan.fig1.at.iter().filter(|&&i| i > 0) {
            let hv = |c: &Config| {
                raw.snapshots
                    .iter()
                    .find(|s| s.config == c.id && s.iteration == it)
                    .map(|s| s.hypervolume)
            };
            let (q, n, s) = (hv(&tr.q), hv(&tr.n), hv(&tr.s));
            ours.push(format!(
                "it. {it}: {} vs {}, {}",
                show(q, RATIO),
                show(n, RATIO),
                show(s, RATIO)
            ));
            cases.push((format!("iteration {it}"), highest(q, n, s)));
        }
        t.rows.push(vec![
            format!(
                "Fig. 1: QMOPSO's front evolves more quickly than NSGA-II's and SPEA-II's ({} robots, population {}; measured as a higher hypervolume at each iteration)",
                plan.fig1.size.robots, plan.fig1.population
            ),
            p.clone(),
            "qualitative (plots only)".into(),
            ours.join("; "),
            verdict(&cases),
        ]);

        // Fig. 2: processing time.
        let sec = |id: &str, robots: usize| {
            by_seed(
                raw,
                |r| r.experiment == "scaling" && r.robots == robots && r.config == id,
                // The solving thread's CPU time where it was measured (wall time
                // in raw data from before): see `super::cpu`.
                |r| Some(r.cpu_seconds.unwrap_or(r.seconds)),
            )
        };
        let nofilter = scaling_configs()
            .into_iter()
            .find(|c| c.algorithm == Algorithm::Qmopso && c.profile == profile && !c.filter);
        let nf_id = nofilter.map(|c| c.id).unwrap_or_default();
        let mut c_fast = Vec::new();
        let mut c_filter = Vec::new();
        let mut c_nf_fast = Vec::new();
        let mut ours = Vec::new();
        let mut ours_f = Vec::new();
        let mut ours_nf = Vec::new();
        for s in &plan.scaling_sizes {
            let (q, n, sp2, nf) = (
                sec(&tr.q.id, s.robots),
                sec(&tr.n.id, s.robots),
                sec(&tr.s.id, s.robots),
                sec(&nf_id, s.robots),
            );
            ours.push(format!(
                "{}: {} vs {}, {}",
                s.robots,
                spread(&q, SECONDS),
                spread(&n, SECONDS),
                spread(&sp2, SECONDS)
            ));
            ours_f.push(format!(
                "{}: {} with vs {} without",
                s.robots,
                spread(&q, SECONDS),
                spread(&nf, SECONDS)
            ));
            ours_nf.push(format!(
                "{}: {} vs {}, {}",
                s.robots,
                spread(&nf, SECONDS),
                spread(&n, SECONDS),
                spread(&sp2, SECONDS)
            ));
            let name = format!("{}", s.robots);
            c_fast.push((name.clone(), lowest_runs(&q, &n, &sp2)));
            c_filter.push((name.clone(), separated_below(&q, &nf)));
            c_nf_fast.push((name, lowest_runs(&nf, &n, &sp2)));
        }
        t.rows.push(vec![
            "Fig. 2: QMOPSO's processing time is lower than NSGA-II's and SPEA-II's (CPU seconds of the solving thread, by robots)".into(),
            p.clone(),
            "qualitative (plot; \"significantly short processing time\")".into(),
            ours.join("; "),
            verdict(&c_fast),
        ]);
        t.rows.push(vec![
            "Fig. 2: filtering lowers QMOPSO's processing time (CPU seconds of the solving thread, by robots)".into(),
            p.clone(),
            "qualitative (plot)".into(),
            ours_f.join("; "),
            verdict(&c_filter),
        ]);
        t.rows.push(vec![
            "Fig. 2: even without filtering QMOPSO is faster than NSGA-II and SPEA-II (CPU seconds of the solving thread, by robots)".into(),
            p.clone(),
            "qualitative (plot)".into(),
            ours_nf.join("; "),
            verdict(&c_nf_fast),
        ]);

        // Fig. 3: feasibility share.
        let mut cases = Vec::new();
        let mut ours = Vec::new();
        for &pop in &plan.populations {
            let v = by_seed(
                raw,
                |r| r.experiment == "popsize" && r.population == pop && r.config == tr.q.id,
                |r| share(r.t_feasibility, r.t_feasibility + r.t_repository).map(|x| x * 100.0),
            );
            ours.push(format!(
                "population {pop}: {} %",
                spread(&v, Format::Fixed(1))
            ));
            cases.push((
                format!("population {pop}"),
                runs_below(&v, NEGLIGIBLE * 100.0),
            ));
        }
        t.rows.push(vec![
            "Fig. 3: the feasibility check takes a negligible share of the repository update time (ours: feasibility / (feasibility + archive update))".into(),
            p.clone(),
            "qualitative (plot)".into(),
            ours.join("; "),
            verdict(&cases),
        ]);

        // Fig. 4: filtering share.
        let mut cases = Vec::new();
        let mut ours = Vec::new();
        for s in &plan.scaling_sizes {
            let v = by_seed(
                raw,
                |r| r.experiment == "scaling" && r.robots == s.robots && r.config == tr.q.id,
                |r| share(r.t_filter, r.seconds).map(|x| x * 100.0),
            );
            ours.push(format!("{}: {} %", s.robots, spread(&v, Format::Sig(2))));
            cases.push((
                format!("{} robots", s.robots),
                runs_below(&v, NEGLIGIBLE * 100.0),
            ));
        }
        t.rows.push(vec![
            "Fig. 4: filtering time is negligible against the whole processing time".into(),
            p.clone(),
            "qualitative (plot)".into(),
            ours.join("; "),
            verdict(&cases),
        ]);
    }
    t
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn verdicts() {
        assert_eq!(verdict(&[]), "undefined (no data)");
        assert_eq!(verdict(&[("a".into(), Some(Tri::Yes))]), "holds");
        assert_eq!(verdict(&[("a".into(), Some(Tri::No))]), "does not hold");
        assert_eq!(
            verdict(&[("a".into(), Some(Tri::Tie))]),
            "does not hold (tie)"
        );
        assert_eq!(
            verdict(&[
                ("a".into(), Some(Tri::Yes)),
                ("b".into(), Some(Tri::No)),
                ("d".into(), Some(Tri::Tie)),
                ("c".into(), None)
            ]),
            "holds at a; does not hold at b; tie at d; undefined at c"
        );
        assert_eq!(lowest(Some(1.0), Some(2.0), None), None);
        assert_eq!(lowest(Some(1.0), Some(2.0), Some(1.0)), Some(Tri::Tie));
        assert_eq!(lowest(Some(3.0), Some(2.0), Some(1.0)), Some(Tri::No));
        assert_eq!(highest(Some(3.0), Some(2.0), Some(1.0)), Some(Tri::Yes));
        assert_eq!(verdict(&[("a".into(), Some(Tri::Noise))]), "within noise");
    }

    fn runs(v: &[(u64, &[f64])]) -> BySeed {
        v.iter().map(|(s, x)| (*s, x.to_vec())).collect()
    }

    #[test]
    fn timing_verdicts_against_the_spread() {
        let fast = runs(&[(1, &[1.0, 1.1, 1.2]), (2, &[2.0, 2.1])]);
        // Paired ratios 1.5, 1.45, 1.15, 1.14 (the third run of seed 1 has no pair).
        let slow = runs(&[(1, &[1.5, 1.6]), (2, &[2.3, 2.4])]);
        // Ratios 1.05, 0.95, 1.05, 0.95: no order.
        let close = runs(&[(1, &[1.05, 1.045]), (2, &[2.1, 1.995])]);
        // Ratios 1.3, 1.27, 1.05, 0.95: the median ratio (1.16) is beyond the
        // margin, but only 3 of 4 pairs (under 80%) have `fast` below.
        let split = runs(&[(1, &[1.3, 1.4]), (2, &[2.1, 1.995])]);
        assert_eq!(separated_below(&fast, &slow), Some(Tri::Yes));
        assert_eq!(separated_below(&slow, &fast), Some(Tri::No));
        assert_eq!(separated_below(&fast, &close), Some(Tri::Noise));
        assert_eq!(separated_below(&fast, &split), Some(Tri::Noise));
        // Every pair agrees, but by 10% only: under the margin.
        let near = runs(&[(1, &[1.1, 1.21, 1.32]), (2, &[2.2, 2.31])]);
        assert_eq!(separated_below(&fast, &near), Some(Tri::Noise));
        assert_eq!(separated_below(&near, &fast), Some(Tri::Noise));
        assert_eq!(separated_below(&fast, &fast), Some(Tri::Tie));
        // One slow run of `fast` among five (another job on the machine): the
        // others decide. Under the rule "medians apart by more than the larger
        // range" this was within noise.
        let steady = runs(&[(1, &[1.0, 1.0, 3.0, 1.0, 1.0])]);
        let slower = runs(&[(1, &[1.5, 1.5, 1.5, 1.5, 1.5])]);
        assert_eq!(separated_below(&steady, &slower), Some(Tri::Yes));
        // Two of five pairs the other way: within noise, whatever the median.
        let mixed = runs(&[(1, &[3.0, 3.0, 1.0, 1.0, 1.0])]);
        assert_eq!(separated_below(&mixed, &slower), Some(Tri::Noise));
        let one = runs(&[(1, &[0.5, 0.5])]);
        assert_eq!(separated_below(&one, &one), Some(Tri::Tie));
        assert_eq!(separated_below(&fast, &BySeed::new()), None);
        assert_eq!(lowest_runs(&fast, &slow, &slow), Some(Tri::Yes));
        assert_eq!(lowest_runs(&fast, &slow, &close), Some(Tri::Noise));
        assert_eq!(lowest_runs(&slow, &fast, &close), Some(Tri::No));
        assert_eq!(runs_below(&fast, 5.0), Some(Tri::Yes));
        assert_eq!(runs_below(&fast, 1.0), Some(Tri::No));
        assert_eq!(runs_below(&fast, 2.05), Some(Tri::Noise));
        assert_eq!(runs_below(&BySeed::new(), 1.0), None);
        assert_eq!(spread(&fast, Format::Fixed(1)), "1.2 [1.0, 2.1]");
    }
}
