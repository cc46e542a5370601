//! The paper side by side: each of its claims, the paper's numbers, ours, and a
//! verdict computed by a fixed rule (stated in the claim), separately for the
//! `scaled` and the `paper` profile (each QMOPSO compared with the baselines that
//! use the same initialization).
//!
//! Timing claims (Figs. 2-4) are judged against the run-to-run noise: every
//! timing case runs several times on the same scenario and seed
//! ([`super::experiment_plan::Plan::timing_repeats`]), each configuration once per repeat
//! cycle, every algorithm on one thread. Two times are compared run by run: one
//! is called lower than the other only when the median ratio of the paired runs
//! is beyond [`MARGIN`] and at least [`AGREE`] of the pairs agree on the order;
//! otherwise the verdict is "within noise". The numbers are shown as
//! `median [min, max]` over all runs.
use std::collections::BTreeMap;

use super::cells::{
    coverage_values, large_sizes, metric_of, metric_values, run_of, share, Table, RATIO, SECONDS,
    SPACING,
};
use super::experiment_plan::{Config, Plan};
use super::experiments::scaling_configs;
use super::raw::{MetricRecord, RawData, RunRecord};
use super::stats::{cell, median, num, Format};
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
/// or which cases hold, which do not and which tie; cases without data are
/// named. Ties are always named by case (`tie at 200, 1000`), as they are
/// beside cases that hold: a quick and a full evaluation, which run other
/// sizes, then read the same at the sizes they share.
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
/// called different: about twice the run-to-run change of one configuration's
/// median time between two evaluations at one commit (`docs/evaluation.md`); a
/// smaller difference is not a finding.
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

/// QMOPSO and the baselines of one profile.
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

/// What every claim's rows are computed from.
struct Ctx<'a> {
    raw: &'a RawData,
    plan: &'a Plan,
    profile: Profile,
    tr: Trio,
}

impl Ctx<'_> {
    /// One row: the claim, the profile, the paper's numbers, ours, the verdict.
    fn row(&self, claim: String, paper: &str, ours: String, verdict: String) -> Vec<String> {
        vec![claim, self.profile.to_string(), paper.into(), ours, verdict]
    }

    /// The three configurations' medians of a metric.
    fn medians(
        &self,
        experiment: &str,
        reference: &str,
        robots: usize,
        field: fn(&MetricRecord) -> Option<f64>,
    ) -> [Option<f64>; 3] {
        let tr = &self.tr;
        [&tr.q, &tr.n, &tr.s].map(|c| {
            let keep = metric_of(experiment, reference, robots, &c.id);
            med(&metric_values(self.raw, keep, field))
        })
    }
}

/// `a vs b, c` of the three configurations' values.
fn versus(v: &[Option<f64>; 3], f: Format) -> String {
    format!("{} vs {}, {}", show(v[0], f), show(v[1], f), show(v[2], f))
}

fn error_ratio(m: &MetricRecord) -> Option<f64> {
    m.error_ratio
}

fn spacing(m: &MetricRecord) -> Option<f64> {
    m.spacing
}

/// One claim: appends its rows (none when it has no data to judge).
type Claim = fn(&Ctx, &mut Vec<Vec<String>>);

/// The claims in table order (for each profile).
const CLAIMS: [Claim; 8] = [
    table2_convergence,
    table2_spacing,
    table3_error_ratio,
    table3_coverage,
    table4_spacing,
    fig1_evolution,
    fig2_times,
    fig3_fig4_shares,
];

/// The claims table.
pub fn table(raw: &RawData) -> Table {
    let mut t = Table::new(
        "claims",
        &format!(
            "The paper's claims against our numbers (medians over the seeds; times and time shares as median [min, max] over {} runs of each of the timing seeds, every algorithm on one thread; one time is called lower only when the median ratio of the paired runs is beyond {:.0}% and at least {:.0}% of the pairs agree: otherwise \"within noise\"; \"negligible\" means below {:.0}% of the compared time)",
            plan_repeats(raw),
            MARGIN * 100.0,
            AGREE * 100.0,
            NEGLIGIBLE * 100.0
        ),
        &["Claim (paper)", "Profile", "Paper's numbers", "Our numbers", "Verdict"],
    );
    let Some(plan) = raw.plan.as_ref() else {
        return t;
    };
    for profile in [Profile::Scaled, Profile::Paper] {
        let ctx = Ctx {
            raw,
            plan,
            profile,
            tr: trio(profile),
        };
        for claim in CLAIMS {
            claim(&ctx, &mut t.rows);
        }
    }
    t
}

/// Table II: NSGA-II converges better at the smallest size.
fn table2_convergence(ctx: &Ctx, rows: &mut Vec<Vec<String>>) {
    let (raw, tr, small) = (ctx.raw, &ctx.tr, ctx.plan.small.size.robots);
    let [eq, en, _] = ctx.medians("small", "true", small, error_ratio);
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
    rows.push(ctx.row(
        format!("Table II: at {small} robots NSGA-II converges better than QMOPSO (lower error ratio, SC(NSGA-II, QMOPSO) > SC(QMOPSO, NSGA-II))"),
        "ER 0.6 (QMOPSO) vs 0.8 (NSGA-II); SC(Q,N) 0.3, SC(N,Q) 0.66",
        format!(
            "ER {} vs {}; SC(Q,N) {}, SC(N,Q) {}",
            show(eq, RATIO),
            show(en, RATIO),
            show(sc_qn, Format::Fixed(2)),
            show(sc_nq, Format::Fixed(2))
        ),
        v,
    ));
}

/// Table II: QMOPSO has the lowest spacing at the smallest size.
fn table2_spacing(ctx: &Ctx, rows: &mut Vec<Vec<String>>) {
    let small = ctx.plan.small.size.robots;
    let s3 = ctx.medians("small", "true", small, spacing);
    rows.push(ctx.row(
        format!("Table II: at {small} robots QMOPSO has the lowest spacing (best diversity)"),
        "31.63 vs 51.45 (NSGA-II), 67.14 (SPEA-II)",
        versus(&s3, SPACING),
        verdict(&[(format!("{small} robots"), lowest(s3[0], s3[1], s3[2]))]),
    ));
}

/// Table III: QMOPSO has the lowest error ratio at the large sizes (against the
/// union, and against the exact fronts where computed).
fn table3_error_ratio(ctx: &Ctx, rows: &mut Vec<Vec<String>>) {
    let raw = ctx.raw;
    for (reference, experiment) in [("union", "quality"), ("exact", "exact")] {
        let mut cases = Vec::new();
        let mut ours = Vec::new();
        for s in &large_sizes(raw) {
            let computed = || {
                raw.exact
                    .iter()
                    .any(|e| e.robots == s.robots && e.front_size.is_some())
            };
            if reference == "exact" && !computed() {
                continue;
            }
            let v = ctx.medians(experiment, reference, s.robots, error_ratio);
            ours.push(format!("{}: {}", s.robots, versus(&v, RATIO)));
            cases.push((format!("{} robots", s.robots), lowest(v[0], v[1], v[2])));
        }
        if cases.is_empty() {
            continue;
        }
        rows.push(ctx.row(
            format!("Table III: QMOPSO has the lowest error ratio for large problems (reference: {reference})"),
            "1000: 0.23 vs 0.32, 0.30; 5000: 0.20 vs 0.31, 0.41; 10000: 0.11 vs 0.26, 0.2 (union)",
            ours.join("; "),
            verdict(&cases),
        ));
    }
}

/// Table III: QMOPSO covers the baselines more than they cover it.
fn table3_coverage(ctx: &Ctx, rows: &mut Vec<Vec<String>>) {
    let (raw, tr) = (ctx.raw, &ctx.tr);
    let mut cases = Vec::new();
    let mut ours = Vec::new();
    for s in &large_sizes(raw) {
        let c =
            |a: &Config, b: &Config| med(&coverage_values(raw, "quality", s.robots, &a.id, &b.id));
        let (qn, nq, qs, sq) = (
            c(&tr.q, &tr.n),
            c(&tr.n, &tr.q),
            c(&tr.q, &tr.s),
            c(&tr.s, &tr.q),
        );
        let f = Format::Fixed(2);
        ours.push(format!(
            "{}: SC(Q,N) {} / SC(N,Q) {}, SC(Q,S) {} / SC(S,Q) {}",
            s.robots,
            show(qn, f),
            show(nq, f),
            show(qs, f),
            show(sq, f)
        ));
        let ok = (|| {
            let (qn, nq, qs, sq) = (qn?, nq?, qs?, sq?);
            Some(tri(qn > nq && qs > sq, qn >= nq && qs >= sq))
        })();
        cases.push((format!("{} robots", s.robots), ok));
    }
    rows.push(ctx.row(
        "Table III: QMOPSO covers NSGA-II and SPEA-II more than they cover it, at every large size".into(),
        "1000: 0.72/0, 0.8/0.1; 5000: 0.9/0.1, 1/0; 10000: 1/0, 0.93/0",
        ours.join("; "),
        verdict(&cases),
    ));
}

/// Table IV: QMOPSO has the lowest spacing at every large size.
fn table4_spacing(ctx: &Ctx, rows: &mut Vec<Vec<String>>) {
    let mut cases = Vec::new();
    let mut ours = Vec::new();
    for s in &large_sizes(ctx.raw) {
        let v = ctx.medians("quality", "union", s.robots, spacing);
        ours.push(format!("{}: {}", s.robots, versus(&v, SPACING)));
        cases.push((format!("{} robots", s.robots), lowest(v[0], v[1], v[2])));
    }
    rows.push(ctx.row(
        "Table IV: QMOPSO has the lowest spacing (best diversity) at every large size".into(),
        "1000: 18.23 vs 23.11, 40.36; 5000: 16.11 vs 35.61, 37.22; 10000: 8.24 vs 19.23, 28.19",
        ours.join("; "),
        verdict(&cases),
    ));
}

/// Fig. 1: QMOPSO's front evolves faster (a higher hypervolume at each iteration).
fn fig1_evolution(ctx: &Ctx, rows: &mut Vec<Vec<String>>) {
    let (plan, tr) = (ctx.plan, &ctx.tr);
    let mut cases = Vec::new();
    let mut ours = Vec::new();
    for &it in plan.fig1.at.iter().filter(|&&i| i > 0) {
        let hv = |c: &Config| {
            let mut snapshots = ctx.raw.snapshots.iter();
            let at = snapshots.find(|s| s.config == c.id && s.iteration == it);
            at.map(|s| s.hypervolume)
        };
        let v = [hv(&tr.q), hv(&tr.n), hv(&tr.s)];
        ours.push(format!("it. {it}: {}", versus(&v, RATIO)));
        cases.push((format!("iteration {it}"), highest(v[0], v[1], v[2])));
    }
    rows.push(ctx.row(
        format!(
            "Fig. 1: QMOPSO's front evolves more quickly than NSGA-II's and SPEA-II's ({} robots, population {}; measured as a higher hypervolume at each iteration)",
            plan.fig1.size.robots, plan.fig1.population
        ),
        "qualitative (plots only)",
        ours.join("; "),
        verdict(&cases),
    ));
}

/// The CPU seconds of the solving thread (wall time in raw data from before it
/// was measured: see `super::cpu`) of one configuration's timing runs.
fn cpu_runs(raw: &RawData, id: &str, robots: usize) -> BySeed {
    by_seed(raw, run_of("scaling", robots, id), |r| {
        Some(r.cpu_seconds.unwrap_or(r.seconds))
    })
}

/// Fig. 2: processing times, with and without the filter.
fn fig2_times(ctx: &Ctx, rows: &mut Vec<Vec<String>>) {
    let tr = &ctx.tr;
    let nofilter = scaling_configs()
        .into_iter()
        .find(|c| c.algorithm == Algorithm::Qmopso && c.profile == ctx.profile && !c.filter);
    let nf_id = nofilter.map(|c| c.id).unwrap_or_default();
    let mut claims = [
        (
            "QMOPSO's processing time is lower than NSGA-II's and SPEA-II's",
            "qualitative (plot; \"significantly short processing time\")",
            Vec::new(),
            Vec::new(),
        ),
        (
            "filtering lowers QMOPSO's processing time",
            "qualitative (plot)",
            Vec::new(),
            Vec::new(),
        ),
        (
            "even without filtering QMOPSO is faster than NSGA-II and SPEA-II",
            "qualitative (plot)",
            Vec::new(),
            Vec::new(),
        ),
    ];
    for s in &ctx.plan.scaling_sizes {
        let ids = [&tr.q.id, &tr.n.id, &tr.s.id, &nf_id];
        let [q, n, sp, nf] = ids.map(|id| cpu_runs(ctx.raw, id, s.robots));
        let spreads = |a: &BySeed| {
            let [a, n, sp] = [a, &n, &sp].map(|x| spread(x, SECONDS));
            format!("{}: {a} vs {n}, {sp}", s.robots)
        };
        let (with, without) = (spread(&q, SECONDS), spread(&nf, SECONDS));
        let found = [
            (spreads(&q), lowest_runs(&q, &n, &sp)),
            (
                format!("{}: {with} with vs {without} without", s.robots),
                separated_below(&q, &nf),
            ),
            (spreads(&nf), lowest_runs(&nf, &n, &sp)),
        ];
        for (claim, (ours, case)) in claims.iter_mut().zip(found) {
            claim.2.push(ours);
            claim.3.push((s.robots.to_string(), case));
        }
    }
    for (claim, paper, ours, cases) in claims {
        rows.push(ctx.row(
            format!("Fig. 2: {claim} (CPU seconds of the solving thread, by robots)"),
            paper,
            ours.join("; "),
            verdict(&cases),
        ));
    }
}

/// Figs. 3 and 4: the feasibility check's share of the repository update and the
/// filtering's share of the processing time are negligible.
fn fig3_fig4_shares(ctx: &Ctx, rows: &mut Vec<Vec<String>>) {
    let (raw, plan, q) = (ctx.raw, ctx.plan, &ctx.tr.q.id);
    let percent = |keep: &dyn Fn(&RunRecord) -> bool, part: fn(&RunRecord) -> Option<f64>| {
        by_seed(raw, keep, |r| part(r).map(|x| x * 100.0))
    };
    let mut cases = Vec::new();
    let mut ours = Vec::new();
    for &pop in &plan.populations {
        let v = percent(
            &|r| r.experiment == "popsize" && r.population == pop && &r.config == q,
            |r| share(r.t_feasibility, r.t_feasibility + r.t_repository),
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
    rows.push(ctx.row(
        format!(
            "Fig. 3: the feasibility check takes a negligible share of the repository update time ({} robots; ours: feasibility / (feasibility + archive update))",
            plan.popsize_size.robots
        ),
        "qualitative (plot)",
        ours.join("; "),
        verdict(&cases),
    ));
    let mut cases = Vec::new();
    let mut ours = Vec::new();
    for s in &plan.scaling_sizes {
        let v = percent(&run_of("scaling", s.robots, q), |r| {
            share(r.t_filter, r.seconds)
        });
        ours.push(format!("{}: {} %", s.robots, spread(&v, Format::Sig(2))));
        cases.push((
            format!("{} robots", s.robots),
            runs_below(&v, NEGLIGIBLE * 100.0),
        ));
    }
    rows.push(ctx.row(
        "Fig. 4: filtering time is negligible against the whole processing time".into(),
        "qualitative (plot)",
        ours.join("; "),
        verdict(&cases),
    ));
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn verdicts() {
        assert_eq!(verdict(&[]), "undefined (no data)");
        assert_eq!(verdict(&[("a".into(), Some(Tri::Yes))]), "holds");
        assert_eq!(verdict(&[("a".into(), Some(Tri::No))]), "does not hold");
        assert_eq!(verdict(&[("a".into(), Some(Tri::Tie))]), "tie at a");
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
