//! What the evaluation runs: scenario sizes, seeds, populations and iterations of
//! every experiment, in a full and a quick variant that share one code path.
use crate::core::solve::{Algorithm, Profile};
use serde::{Deserialize, Serialize};

/// One optimizer configuration compared in the evaluation.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct Config {
    /// Short id used in the raw files (`qmopso-scaled`, `nsga2-paper`, ...).
    pub id: String,
    /// Name shown in tables and legends (`QMOPSO (scaled)`, ...).
    pub label: String,
    /// Search algorithm.
    pub algorithm: Algorithm,
    /// QMOPSO profile, and the initialization the genetic baselines share with it.
    pub profile: Profile,
    /// Battery filter applied (Algorithm 1 line 3).
    pub filter: bool,
}

impl Config {
    /// A configuration with the filter on.
    pub fn new(algorithm: Algorithm, profile: Profile) -> Config {
        let name = match algorithm {
            Algorithm::Qmopso => "QMOPSO",
            Algorithm::Nsga2 => "NSGA-II",
            Algorithm::Spea2 => "SPEA-II",
            Algorithm::Exact => "exact",
        };
        let label = match (algorithm, profile) {
            (Algorithm::Qmopso, p) => format!("{name} ({p})"),
            (Algorithm::Exact, _) => name.to_string(),
            (_, p) => format!("{name} ({p} init)"),
        };
        Config {
            id: format!("{algorithm}-{profile}"),
            label,
            algorithm,
            profile,
            filter: true,
        }
    }

    /// The same configuration without the battery filter.
    pub fn unfiltered(mut self) -> Config {
        self.id.push_str("-nofilter");
        self.label.push_str(", no filter");
        self.filter = false;
        self
    }
}

/// The six configurations every comparison uses: QMOPSO in both profiles, NSGA-II
/// and SPEA-II with both initializations.
pub fn configs() -> Vec<Config> {
    let mut out = Vec::new();
    for algorithm in [Algorithm::Qmopso, Algorithm::Nsga2, Algorithm::Spea2] {
        for profile in [Profile::Scaled, Profile::Paper] {
            out.push(Config::new(algorithm, profile));
        }
    }
    out
}

/// A scenario size: robots and the generator's demand `D`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct Size {
    /// Robots in the fleet.
    pub robots: usize,
    /// Sub-task requirements uniform in `1..=demand` per kind.
    pub demand: u32,
}

/// The demand used for a fleet of `robots`: the spec's pairs (10, 1), (1000, 4),
/// (5000, 10), (10000, 20), linear in between, rounded, at least 1 (and 20 above
/// 10,000 robots).
pub fn demand_for(robots: usize) -> u32 {
    const ANCHORS: [(f64, f64); 4] = [(10.0, 1.0), (1000.0, 4.0), (5000.0, 10.0), (10000.0, 20.0)];
    let n = robots as f64;
    let mut d = ANCHORS[ANCHORS.len() - 1].1;
    if n <= ANCHORS[0].0 {
        d = ANCHORS[0].1;
    } else {
        for w in ANCHORS.windows(2) {
            let ((x0, y0), (x1, y1)) = (w[0], w[1]);
            if n <= x1 {
                d = y0 + (y1 - y0) * (n - x0) / (x1 - x0);
                break;
            }
        }
    }
    (d.round() as u32).max(1)
}

impl Size {
    /// `robots` robots with demand `demand`.
    pub const fn new(robots: usize, demand: u32) -> Size {
        Size { robots, demand }
    }

    /// The size with the demand of [`demand_for`].
    pub fn scaled(robots: usize) -> Size {
        Size {
            robots,
            demand: demand_for(robots),
        }
    }
}

/// Test case 1 at the smallest size (paper Table II): against the enumerated true
/// front, on the first seeds whose true front is non-empty.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SmallPlan {
    /// Scenario size (10 robots, D = 1).
    pub size: Size,
    /// Population of every algorithm.
    pub population: usize,
    /// Iterations after the initial population.
    pub iterations: usize,
    /// Number of seeds with a non-empty true front wanted.
    pub seeds: usize,
    /// Most seeds scanned for them.
    pub max_scan: u64,
}

/// Fig. 1: fronts at several iterations.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SnapshotPlan {
    /// Scenario size.
    pub size: Size,
    /// Population.
    pub population: usize,
    /// Iterations.
    pub iterations: usize,
    /// Iterations whose front is recorded (0 = after initialization).
    pub at: Vec<usize>,
}

/// The exact reference fronts.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ExactPlan {
    /// Scenario sizes; a size also in the quality benchmark reuses its runs.
    pub sizes: Vec<Size>,
    /// Seeds per size beyond the quality benchmark's (at most the seed count).
    pub seeds_new: usize,
    /// Time limit of one exact front, seconds.
    pub limit_seconds: f64,
}

/// The regret of the selected coalitions (both coverage modes).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct RegretPlan {
    /// Sizes against the exact front's PROMETHEE II choice (against the exact
    /// extremes where the exact front does not finish within `front_limit_seconds`).
    pub front_sizes: Vec<Size>,
    /// Sizes against the exact extremes only.
    pub extreme_sizes: Vec<Size>,
    /// Time limit of one exact front, seconds.
    pub front_limit_seconds: f64,
    /// Time limit of one exact extreme (cheapest, smallest), seconds.
    pub extreme_limit_seconds: f64,
}

/// Everything the evaluation runs.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Plan {
    /// `full` or `quick`.
    pub mode: String,
    /// Scenario seeds of the quality benchmark (and the first seed scanned for
    /// the smallest size).
    pub seeds: Vec<u64>,
    /// Seeds of the timing experiments (Figs. 2-4).
    pub timing_seeds: Vec<u64>,
    /// Runs of every timing case (same scenario, same seed): their range is the
    /// run-to-run spread the timing verdicts compare differences with.
    #[serde(default = "one")]
    pub timing_repeats: usize,
    /// Test case 1 at 10 robots.
    pub small: SmallPlan,
    /// Quality benchmark and test case 1 at the larger sizes (population, iterations).
    pub quality_sizes: Vec<Size>,
    /// Population of the quality benchmark.
    pub population: usize,
    /// Iterations of the quality benchmark.
    pub iterations: usize,
    /// Generations of the long NSGA-II reference runs at the largest size.
    pub long_generations: usize,
    /// Fig. 1.
    pub fig1: SnapshotPlan,
    /// Fig. 2 and Fig. 4: fleet sizes.
    pub scaling_sizes: Vec<Size>,
    /// Fig. 3: fleet size.
    pub popsize_size: Size,
    /// Fig. 3: population sizes.
    pub populations: Vec<usize>,
    /// Exact reference fronts.
    pub exact: ExactPlan,
    /// The regret tables.
    #[serde(default)]
    pub regret: RegretPlan,
    /// Sizes of the quality benchmark in coverage `subtasks`.
    #[serde(default)]
    pub subtasks_sizes: Vec<Size>,
}

fn one() -> usize {
    1
}

impl Plan {
    /// The full evaluation: `seeds` scenario seeds from `first_seed` (5 by default).
    pub fn full(seeds: usize, first_seed: u64) -> Plan {
        let seeds = seeds.max(1);
        let list: Vec<u64> = (first_seed..first_seed + seeds as u64).collect();
        Plan {
            mode: "full".into(),
            timing_seeds: list.iter().copied().take(3).collect(),
            timing_repeats: 5,
            seeds: list,
            small: SmallPlan {
                size: Size::new(10, 1),
                population: 200,
                iterations: 100,
                seeds,
                max_scan: 1000,
            },
            quality_sizes: vec![
                Size::new(10, 1),
                Size::new(1000, 4),
                Size::new(5000, 10),
                Size::new(10000, 20),
            ],
            population: 100,
            iterations: 100,
            long_generations: 1000,
            fig1: SnapshotPlan {
                size: Size::new(5000, 10),
                population: 200,
                iterations: 100,
                at: vec![0, 5, 10, 25, 50, 100],
            },
            scaling_sizes: [10, 100, 500, 1000, 2000, 5000, 10000]
                .into_iter()
                .map(Size::scaled)
                .collect(),
            popsize_size: Size::new(10000, 20),
            populations: vec![25, 50, 100, 200, 400],
            exact: ExactPlan {
                sizes: vec![Size::new(1000, 4), Size::new(2000, 6)],
                seeds_new: 3,
                limit_seconds: 120.0,
            },
            regret: RegretPlan {
                front_sizes: vec![Size::scaled(1000), Size::scaled(2000)],
                extreme_sizes: vec![Size::scaled(5000), Size::scaled(10000)],
                front_limit_seconds: 60.0,
                extreme_limit_seconds: 30.0,
            },
            subtasks_sizes: [1000, 2000, 5000, 10000]
                .into_iter()
                .map(Size::scaled)
                .collect(),
        }
    }

    /// The quick evaluation (CI): the same experiments on smaller sizes, fewer seeds
    /// and iterations (2 seeds by default).
    pub fn quick(seeds: usize, first_seed: u64) -> Plan {
        let seeds = seeds.max(1);
        let list: Vec<u64> = (first_seed..first_seed + seeds as u64).collect();
        Plan {
            mode: "quick".into(),
            timing_seeds: list.iter().copied().take(1).collect(),
            // One timing seed: 15 runs of each case give the claims' paired
            // verdicts 15 pairs (runs of at most 1,000 robots: seconds in all).
            timing_repeats: 15,
            seeds: list,
            small: SmallPlan {
                size: Size::new(10, 1),
                population: 50,
                iterations: 20,
                seeds,
                max_scan: 200,
            },
            quality_sizes: vec![Size::new(10, 1), Size::new(200, 2), Size::new(1000, 4)],
            population: 50,
            iterations: 30,
            long_generations: 150,
            fig1: SnapshotPlan {
                size: Size::new(1000, 4),
                population: 50,
                iterations: 30,
                at: vec![0, 5, 10, 30],
            },
            scaling_sizes: [10, 200, 1000].into_iter().map(Size::scaled).collect(),
            popsize_size: Size::new(1000, 4),
            populations: vec![20, 50],
            exact: ExactPlan {
                sizes: vec![Size::new(200, 2), Size::new(300, 3)],
                seeds_new: 1,
                limit_seconds: 60.0,
            },
            regret: RegretPlan {
                front_sizes: vec![Size::new(200, 2), Size::new(300, 3)],
                extreme_sizes: vec![Size::scaled(1000)],
                front_limit_seconds: 30.0,
                extreme_limit_seconds: 10.0,
            },
            subtasks_sizes: vec![Size::new(200, 2), Size::scaled(1000)],
        }
    }

    /// The largest quality size (where convergence and the long runs are measured).
    pub fn largest(&self) -> Option<Size> {
        self.quality_sizes.iter().copied().max_by_key(|s| s.robots)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn demand_interpolates_the_spec_pairs() {
        assert_eq!(demand_for(1), 1);
        assert_eq!(demand_for(10), 1);
        assert_eq!(demand_for(100), 1);
        assert_eq!(demand_for(1000), 4);
        assert_eq!(demand_for(2000), 6);
        assert_eq!(demand_for(5000), 10);
        assert_eq!(demand_for(10000), 20);
        assert_eq!(demand_for(50000), 20);
    }

    #[test]
    fn six_configs_with_unique_ids() {
        let c = configs();
        assert_eq!(c.len(), 6);
        let mut ids: Vec<&str> = c.iter().map(|c| c.id.as_str()).collect();
        ids.sort_unstable();
        ids.dedup();
        assert_eq!(ids.len(), 6);
        assert_eq!(c[0].id, "qmopso-scaled");
        assert_eq!(
            Config::new(Algorithm::Qmopso, Profile::Paper)
                .unfiltered()
                .id,
            "qmopso-paper-nofilter"
        );
    }
}
